"""Shape features of an item segment for the learned selector."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.errors import GraspkitError, InvalidParameterError
from graspkit.strategy.features import FEATURE_NAMES, segment_features

F = {name: i for i, name in enumerate(FEATURE_NAMES)}


def _top_face(a: float = 0.20, b: float = 0.10, z: float = 0.05, step: float = 0.003) -> np.ndarray:
    x, y = np.meshgrid(np.arange(-a / 2, a / 2, step), np.arange(-b / 2, b / 2, step))
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def _cylinder_side(r: float = 0.03, h: float = 0.15, step: float = 0.003) -> np.ndarray:
    t, z = np.meshgrid(np.linspace(0, np.pi, int(np.pi * r / step)), np.arange(0, h, step))  # the half a camera sees
    return np.column_stack([r * np.cos(t).ravel(), z.ravel(), r * np.sin(t).ravel()])  # lying along y


def test_a_flat_face_is_one_level_plane_with_its_extents():
    pts = _top_face()
    f = segment_features(pts)
    assert f.shape == (len(FEATURE_NAMES),) and np.isfinite(f).all()
    assert f[F["extent_major_m"]] == pytest.approx(0.20, abs=0.01)
    assert f[F["extent_middle_m"]] == pytest.approx(0.10, abs=0.01)
    assert f[F["extent_minor_m"]] < 1e-6 and f[F["height_m"]] < 1e-6
    assert f[F["plane_inlier_frac"]] > 0.95 and f[F["plane_tilt_rad"]] < 0.02
    assert f[F["log_points"]] == pytest.approx(np.log(len(pts)))


def test_a_lying_cylinder_fits_its_radius():
    f = segment_features(_cylinder_side(0.03))
    assert f[F["cyl_inlier_frac"]] > 0.8 and f[F["cyl_radius_m"]] == pytest.approx(0.03, abs=0.004)
    assert f[F["height_m"]] == pytest.approx(0.03, abs=0.004)
    assert f[F["curv_mean"]] > segment_features(_top_face())[F["curv_mean"]]


def test_features_are_deterministic_and_do_not_depend_on_the_frame_except_through_up():
    pts = _top_face(0.12, 0.08) + np.random.default_rng(1).normal(0, 5e-4, (1, 3))
    a, b = segment_features(pts, rng=0), segment_features(pts, rng=0)
    assert np.array_equal(a, b)
    ang = 0.7
    R = np.array([[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]])
    turned = segment_features(pts @ R.T + [0.3, -0.2, 0.1], rng=0)
    for name in ("extent_major_m", "extent_middle_m", "height_m", "plane_inlier_frac", "plane_tilt_rad", "log_points"):
        assert turned[F[name]] == pytest.approx(a[F[name]], abs=5e-3), name  # within a 4 mm voxel
    side_up = segment_features(pts, up=(1.0, 0.0, 0.0), rng=0)
    assert side_up[F["plane_tilt_rad"]] == pytest.approx(np.pi / 2, abs=0.02)
    assert side_up[F["height_m"]] == pytest.approx(0.12, abs=0.01)


def test_bad_inputs_raise_typed_errors():
    with pytest.raises(InvalidParameterError, match="up"):
        segment_features(_top_face(), up=(0.0, 0.0, 0.0))
    with pytest.raises(GraspkitError):
        segment_features(np.zeros((5, 3)))
