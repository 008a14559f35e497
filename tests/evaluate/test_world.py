"""The World an outcome is judged in: bodies, ray casts, mass, item properties."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspkit.evaluate.world import (DEFAULT_DENSITY, ITEM, OTHER, SUPPORT, ItemProps, item_props, make_world,
                                     ray_intersector)


def _box(size, center):
    m = trimesh.creation.box(size)
    m.apply_translation(center)
    return m


BOX = _box((0.1, 0.1, 0.05), (0.0, 0.0, 0.025))


def test_casts_find_the_item_top_the_table_and_misses():
    world = make_world(BOX, mass=0.3)
    origins = np.array([[0.0, 0.0, 0.3], [0.3, 0.0, 0.3], [0.0, 0.0, 0.3]])
    dirs = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    dist, body, normal = world.cast(origins, dirs)
    assert dist[0] == pytest.approx(0.25, abs=1e-6) and body[0] == ITEM
    assert dist[1] == pytest.approx(0.30, abs=1e-6) and body[1] == SUPPORT  # the bare table top at z = 0
    assert np.isinf(dist[2]) and body[2] == -1 and np.all(normal[2] == 0)
    np.testing.assert_allclose(normal[:2], [[0, 0, 1], [0, 0, 1]], atol=1e-9)  # facing the rays
    assert np.all(np.einsum("ij,ij->i", normal, dirs) <= 0)


def test_cast_keeps_any_leading_shape():
    world = make_world(BOX, mass=0.3)
    origins = np.zeros((2, 3, 3)) + [0.0, 0.0, 0.5]
    dirs = np.zeros((2, 3, 3)) + [0.0, 0.0, -1.0]
    dist, body, normal = world.cast(origins, dirs)
    assert dist.shape == body.shape == (2, 3) and normal.shape == (2, 3, 3)
    assert np.all(body == ITEM)
    empty = world.cast(np.zeros((0, 3)), np.zeros((0, 3)), normals=False)
    assert empty[0].shape == (0,) and empty[2] is None


def test_mass_defaults_to_density_times_volume():
    world = make_world(BOX)
    assert world.mass == pytest.approx(DEFAULT_DENSITY * 0.1 * 0.1 * 0.05, rel=1e-6)
    np.testing.assert_allclose(world.com, [0.0, 0.0, 0.025], atol=1e-9)
    assert make_world(BOX, mass=1.25).mass == 1.25


def test_other_items_of_a_scene_are_their_own_body():
    from types import SimpleNamespace

    other = _box((0.05, 0.05, 0.05), (0.2, 0.0, 0.025))
    items = [SimpleNamespace(name=f"i{k}", spec=ItemProps(name=f"i{k}", weight_kg=0.2), mesh=m, pose=np.eye(4),
                             label=k + 1) for k, m in enumerate((BOX, other))]
    world = make_world(scene=SimpleNamespace(items=items, tote=None), item_index=0)
    _, body, _ = world.cast(np.array([[0.2, 0.0, 0.3], [0.0, 0.0, 0.3]]), np.array([[0, 0, -1.0], [0, 0, -1.0]]))
    assert list(body) == [OTHER, ITEM]
    assert world.mass == pytest.approx(0.2) and world.props.name == "i0"


def test_item_props_from_specs_names_and_nothing():
    assert item_props(None) == (ItemProps(), None)
    from types import SimpleNamespace

    spec = SimpleNamespace(name="x", porous=True, deformable=False, flimsy=False, has_label=True, weight_kg=0.4)
    props, pose = item_props(spec)
    assert props == ItemProps(name="x", porous=True, has_label=True, weight_kg=0.4) and pose is None
    props, _ = item_props("mesh_cup")  # a catalog name
    assert props.name == "mesh_cup" and props.porous


def test_ray_intersector_reports_the_first_face_or_minus_one():
    engine = ray_intersector(BOX)
    tri = np.asarray(engine.intersects_first(np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 1.0]]),
                                             np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])))
    assert tri[1] == -1 and 0 <= tri[0] < len(BOX.faces)
    assert BOX.triangles[tri[0]][:, 2] == pytest.approx([0.05, 0.05, 0.05])  # the top face
