"""Tests of graspkit.scene.meshes: scan repair, primitives, lattice sampling, stable poses."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspkit.errors import ModelFileError
from graspkit.scene import get_item
from graspkit.scene.meshes import (
    MODEL_ARCHIVE,
    clean_scan,
    cylinder_mesh,
    load_model_archive,
    repair_scan,
    stable_poses,
    surface_lattice,
)


def _broken_box(rng: np.random.Generator) -> trimesh.Trimesh:
    """A scan-like box: a triangle soup with holes, duplicate faces, NaN vertices and spikes."""
    box = trimesh.creation.box(extents=(0.12, 0.08, 0.04)).subdivide().subdivide().subdivide()
    v, f = box.vertices, box.faces
    keep = rng.random(len(f)) > 0.08  # 8 % of the faces missing: holes everywhere
    f = f[keep]
    soup_v = v[f].reshape(-1, 3) + rng.normal(0, 2e-4, (len(f) * 3, 3))
    soup_f = np.arange(len(soup_v)).reshape(-1, 3)
    soup_f = np.vstack([soup_f, soup_f[:50]])  # duplicates
    nan_v = np.vstack([soup_v, [[np.nan, 0, 0]]])
    spike = np.array([[len(nan_v) - 1, 0, 1], [0, 1, len(soup_v) // 2]])  # a NaN face and a long sliver
    return trimesh.Trimesh(nan_v, np.vstack([soup_f, spike]), process=False)


def test_repair_turns_a_broken_scan_into_a_solid():
    broken = _broken_box(np.random.default_rng(0))
    assert not broken.is_watertight
    cleaned = clean_scan(broken)
    assert np.isfinite(cleaned.vertices).all()
    solid = repair_scan(broken, model="solid")
    assert solid.is_watertight and solid.volume > 0
    assert solid.volume == pytest.approx(0.12 * 0.08 * 0.04, rel=0.15)
    assert np.sort(solid.extents) == pytest.approx([0.04, 0.08, 0.12], abs=0.006)
    assert np.allclose(solid.center_mass, 0, atol=1e-9)
    hull = repair_scan(broken, dimensions_m=(0.10, 0.07, 0.035), model="hull")
    assert hull.extents == pytest.approx([0.10, 0.07, 0.035], abs=1e-6)  # official order x, y, z


def test_repair_keeps_a_ring_open():
    ring = trimesh.creation.annulus(r_min=0.03, r_max=0.05, height=0.05, sections=48)
    solid = repair_scan(ring, model="solid")
    assert solid.is_watertight
    assert solid.volume == pytest.approx(ring.volume, rel=0.2)
    assert not solid.contains([[0.0, 0.0, 0.0]])[0]  # the hole stays a hole


def test_shipped_scan_matches_a_rebuild(real_data):
    spec = get_item("glue_sticks")
    rebuilt = repair_scan(real_data / spec.mesh_path, dimensions_m=spec.scan_dimensions_m, model=spec.scan_model)
    shipped, poses = load_model_archive()
    assert len(shipped) == 16 and len(poses) == 40
    assert np.allclose(shipped["glue_sticks"].vertices, rebuilt.vertices, atol=1e-6)
    assert np.array_equal(shipped["glue_sticks"].faces, rebuilt.faces)
    tfs, probs = stable_poses(shipped["glue_sticks"])
    assert np.allclose(tfs, poses["glue_sticks"][0], atol=1e-6) and np.allclose(probs, poses["glue_sticks"][1])


def test_archive_is_small_and_pickle_free():
    assert MODEL_ARCHIVE.stat().st_size < 2_000_000
    with np.load(MODEL_ARCHIVE, allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)


def test_bad_mesh_file(tmp_path):
    with pytest.raises(ModelFileError, match="not found"):
        clean_scan(tmp_path / "none.obj")
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\n")
    with pytest.raises(ModelFileError):
        clean_scan(bad)


@pytest.mark.parametrize("dims, axis", [((0.025, 0.085, 0.03), 1), ((0.097, 0.096, 0.049), 2), ((0.2, 0.06, 0.061), 0)])
def test_cylinder_axis_is_the_odd_dimension(dims, axis):
    cyl = cylinder_mesh(dims)
    assert cyl.extents[axis] == pytest.approx(dims[axis])
    others = [i for i in range(3) if i != axis]
    diameter = 0.5 * (dims[others[0]] + dims[others[1]])
    assert cyl.extents[others] == pytest.approx([diameter, diameter], rel=0.01)


def test_surface_lattice_covers_the_surface():
    from scipy.spatial import cKDTree

    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.05)
    pts = surface_lattice(mesh.vertices, mesh.faces, 0.004)
    probe, _ = trimesh.sample.sample_surface(mesh, 5000, seed=1)
    assert cKDTree(pts).query(probe)[0].max() <= 0.004
    _, dist, _ = trimesh.proximity.closest_point(mesh, pts[::50])
    assert dist.max() < 1e-9


def test_stable_poses_of_a_box():
    box = trimesh.creation.box(extents=(0.3, 0.2, 0.02))
    tfs, probs = stable_poses(box)
    assert probs.sum() == pytest.approx(1.0)
    up = np.abs(tfs[np.argmax(probs)][2, :3])
    assert np.argmax(up) == 2  # most likely: lying on its large face
    for t in tfs:
        z = (box.vertices @ t[:3, :3].T + t[:3, 3])[:, 2]
        assert z.min() == pytest.approx(0.0, abs=1e-9)
