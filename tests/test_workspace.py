"""The one tote/bin type (graspkit.workspace.Tote) and its users."""

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.workspace import ARC_BIN, ARC_TOTE, Tote


def test_defaults_are_the_arc_tote_and_every_copy_is_the_same_type():
    from graspkit.cna.params import ARC2017_TOTE, StowParams, ToteGeometry
    from graspkit.scene import ARC_TOTE as scene_tote
    from graspkit.strategy.clutter import ClutterParams

    assert scene_tote is ARC_TOTE and ARC_TOTE.inner_size == (0.60, 0.39, 0.33)
    assert isinstance(ToteGeometry(), Tote) and ARC2017_TOTE.size == ARC_TOTE.inner_size
    assert ClutterParams().tote.inner_size == ARC_TOTE.inner_size
    assert StowParams(tote={"size": (0.4, 0.3, 0.2)}).tote.inner_size == (0.4, 0.3, 0.2)
    assert StowParams(tote={"inner_size": (0.4, 0.3, 0.2), "name": "x"}).tote.name == "x"


def test_validation_names_the_bad_value():
    with pytest.raises(InvalidParameterError, match="inner_size"):
        Tote(inner_size=(0.6, 0.0, 0.3))
    with pytest.raises(InvalidParameterError, match="origin"):
        Tote(origin=(0, np.nan, 0))
    with pytest.raises(InvalidParameterError, match="east"):
        Tote(east=(0, 0, 0))
    with pytest.raises(InvalidParameterError, match="wall_thickness"):
        Tote(wall_thickness=-0.01)
    with pytest.raises(InvalidParameterError, match="parallel to up"):
        Tote(east=(0, 0, 1)).axes(np.array([0.0, 0, 1]))


def test_axes_heights_and_inside_in_a_rotated_shifted_frame():
    up = np.array([0.0, -1.0, 0.0])  # camera-like frame: up is -y
    tote = Tote(inner_size=(0.6, 0.4, 0.3), origin=(0.1, 0.5, 0.2), east=(0, 0, 2.0))
    east, north = tote.axes(up)
    np.testing.assert_allclose(east, [0, 0, 1])
    np.testing.assert_allclose(north, np.cross(up, east))
    assert tote.floor_height(up) == pytest.approx(-0.5)
    o = np.array(tote.origin)
    pts = np.array([o + 0.1 * up, o + 0.001 * up, o + 0.1 * up + 0.29 * east, o + 0.1 * up + 0.1 * north,
                    o + 0.1 * up + 0.25 * north, [np.nan, 0, 0]])
    np.testing.assert_allclose(tote.heights(pts[:2], up), [0.1, 0.001])
    inside = tote.inside(pts, up, floor_margin=0.005, wall_margin=0.02)
    np.testing.assert_array_equal(inside, [True, False, False, True, False, False])


def test_tote_frame_bounds_contains_and_meshes():
    sx, sy, sz = ARC_BIN.inner_size
    np.testing.assert_allclose(ARC_BIN.inner_bounds, [[-sx / 2, -sy / 2, 0], [sx / 2, sy / 2, sz]])
    assert ARC_BIN.contains([[0, 0, 0.1]]).all() and not ARC_BIN.contains([[0, 0, sz + 0.01]]).any()
    assert not ARC_BIN.contains([[sx / 2 - 0.01, 0, 0.1]], margin=0.02).any()
    mesh = ARC_TOTE.meshes()
    t = ARC_TOTE.wall_thickness
    np.testing.assert_allclose(mesh.bounds[1], [0.30 + t, 0.195 + t, 0.33])


def test_positional_fields_keep_the_scene_order():
    t = Tote((0.5, 0.4, 0.2), 0.01, 0.02, "bin", "measured")
    assert (t.wall_thickness, t.floor_thickness, t.name, t.source) == (0.01, 0.02, "bin", "measured")
    assert t.origin == (0.0, 0.0, 0.0) and t.east == (1.0, 0.0, 0.0)
