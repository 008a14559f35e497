"""CNA stages 1-2 (graspkit.cna.shape): the voxel grid and the plane or cylinder."""

import numpy as np
import pytest

from graspkit.cna.params import DownsampleParams, ShapeParams
from graspkit.cna.shape import downsample, extract_shape, model_normals


def _box_top(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.05, 0.05, (n, 2)), 0.105 + rng.normal(0, 5e-4, n)])


def _can(n=3000, r=0.035, seed=0):
    rng = np.random.default_rng(seed)
    t, z = rng.uniform(0, np.pi, n), rng.uniform(-0.06, 0.06, n)  # a can lying along y, its top half seen
    return np.column_stack([r * np.cos(t), z, r * np.sin(t)])


def test_downsample_keeps_one_point_per_voxel():
    pts = _box_top()
    out = downsample(pts, DownsampleParams(leaf_size=0.01))
    assert 50 <= len(out) <= 121  # a 10 cm square in 1 cm voxels
    assert np.all(np.abs(out[:, 2] - 0.105) < 3e-3)


def test_extract_shape_finds_the_level_plane_with_an_outward_normal():
    fit, reason = extract_shape(_box_top(), params=ShapeParams(shape="plane"), rng=0)
    assert reason == "" and fit.kind == "plane"
    assert fit.model.normal @ np.array([0, 0, 1.0]) > 0.999
    assert len(fit.inliers) > 2500 and fit.rms < 1e-3
    np.testing.assert_allclose(model_normals(fit, np.zeros((3, 3))), np.tile(fit.model.normal, (3, 1)))


def test_extract_shape_finds_a_lying_can_and_radial_normals():
    fit, reason = extract_shape(_can(), params=ShapeParams(shape="cylinder"), rng=0)
    assert reason == "" and fit.kind == "cylinder"
    assert fit.model.radius == pytest.approx(0.035, abs=2e-3)
    assert abs(fit.model.axis[1]) > 0.99
    n = model_normals(fit, np.array([[0.0, 0.0, 0.035]]))
    assert abs(n[0, 2]) > 0.99
