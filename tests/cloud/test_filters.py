"""Tests of graspkit.cloud.filters: masks, voxel grid (PCL semantics), outlier removal."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from graspkit.cloud import filters
from graspkit.cloud.filters import (
    VoxelGridParams,
    crop_box,
    finite_mask,
    radius_outlier_removal,
    statistical_outlier_removal,
    voxel_downsample,
    voxel_grid,
)
from graspkit.cloud.types import Cloud
from graspkit.errors import EmptyCloudError, InvalidCloudError, InvalidParameterError


# -- references written the slow, obvious way ------------------------------------------------------
def _voxel_reference(pts: np.ndarray, leaf: float) -> dict[tuple[int, int, int], np.ndarray]:
    groups: dict[tuple[int, int, int], list[np.ndarray]] = {}
    for p in pts:
        groups.setdefault(tuple(np.floor(p / leaf).astype(int)), []).append(p)
    return {key: np.mean(v, axis=0) for key, v in groups.items()}


def _sor_reference(pts: np.ndarray, k: int, std_ratio: float) -> np.ndarray:
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    mean_d = np.sort(d, axis=1)[:, 1 : k + 1].mean(axis=1)
    return mean_d <= mean_d.mean() + std_ratio * mean_d.std(ddof=1)


points_st = arrays(
    np.float64,
    st.tuples(st.integers(1, 300), st.just(3)),
    elements=st.floats(-0.5, 0.5, allow_nan=False, width=64),
)
leaf_st = st.sampled_from([0.003, 0.005, 0.01, 0.037, 0.1])


# -- masks -----------------------------------------------------------------------------------------
def test_finite_mask_keeps_rows_and_flags_nan_and_inf():
    pts = np.array([[0, 0, 0], [np.nan, 0, 0], [0, np.inf, 0], [1, 2, 3.0]])
    assert finite_mask(pts).tolist() == [True, False, False, True]
    cloud = Cloud(np.array([[np.nan] * 3, [0.1, 0.2, 0.3]]), width=1, height=2)
    assert finite_mask(cloud).tolist() == [False, True]


def test_finite_mask_rejects_bad_shapes():
    with pytest.raises(InvalidCloudError, match="transpose"):
        finite_mask(np.zeros((3, 10)))


def test_crop_box_is_inclusive_and_nan_rows_are_outside():
    pts = np.array([[0, 0, 0], [1, 1, 1], [1.0000001, 0.5, 0.5], [np.nan, 0.5, 0.5], [0.5, 0.5, 0.5]])
    assert crop_box(pts, [0, 0, 0], [1, 1, 1]).tolist() == [True, True, False, False, True]
    assert crop_box(pts, [-np.inf] * 3, [np.inf] * 3).tolist() == [True, True, True, False, True]


@pytest.mark.parametrize("lower, upper, match", [([1, 0, 0], [0, 1, 1], "lower <= upper"), ([0, 0], [1, 1, 1], "3 numbers")])
def test_crop_box_bad_corners(lower, upper, match):
    with pytest.raises(InvalidParameterError, match=match):
        crop_box(np.zeros((2, 3)), lower, upper)


# -- voxel grid: known answers -----------------------------------------------------------------------
def test_voxel_grid_known_centroids_counts_and_order():
    pts = np.array([[0.001, 0.001, 0.001], [0.003, 0.004, 0.002], [0.012, 0.001, 0.001], [-0.001, 0.0, 0.0]])
    res = voxel_grid(pts, 0.005, return_inverse=True)
    # voxels ordered by linear index, x fastest: (-1,0,0), (0,0,0), (2,0,0)
    np.testing.assert_allclose(res.points, [[-0.001, 0, 0], [0.002, 0.0025, 0.0015], [0.012, 0.001, 0.001]])
    assert res.counts.tolist() == [1, 2, 1]
    assert res.inverse.tolist() == [1, 1, 2, 0]
    np.testing.assert_allclose(voxel_downsample(pts, 0.005), res.points)


def test_voxel_grid_matches_reference_on_real_cloud(real_data):
    from graspkit import read_cloud

    cloud = read_cloud(real_data / "clouds" / "haf" / "pcd2.pcd")
    pts = cloud.points
    res = voxel_grid(cloud, 0.005)
    ref = _voxel_reference(pts, 0.005)
    assert len(res.points) == len(ref)
    got = {tuple(np.floor(c / 0.005).astype(int)): c for c in res.points}
    assert set(got) == set(ref)
    for key, c in ref.items():
        np.testing.assert_allclose(got[key], c, atol=1e-12)
    assert res.counts.sum() == len(pts) and len(res.points) < len(pts) / 2


def test_voxel_grid_skips_nan_rows_and_reports_them_in_inverse():
    pts = np.array([[0.0, 0, 0], [np.nan, np.nan, np.nan], [0.001, 0, 0]])
    cloud = Cloud(pts, width=3, height=1)
    res = voxel_grid(cloud, 0.01, return_inverse=True)
    assert res.counts.tolist() == [2]
    assert res.inverse.tolist() == [0, -1, 0]
    assert voxel_grid(pts, 0.01).inverse is None


def test_voxel_grid_min_points_per_voxel_drops_sparse_voxels():
    pts = np.array([[0.0, 0, 0], [0.001, 0, 0], [0.002, 0, 0], [0.5, 0.5, 0.5]])
    res = voxel_grid(pts, 0.01, min_points_per_voxel=2, return_inverse=True)
    np.testing.assert_allclose(res.points, [[0.001, 0, 0]])
    assert res.inverse.tolist() == [0, 0, 0, -1]


def test_voxel_grid_fields_mean_normals_and_label_mode():
    pts = np.array([[0.0, 0, 0], [0.001, 0, 0], [0.002, 0, 0], [0.5, 0.5, 0.5]])
    normals = np.array([[0, 0, 1.0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    label = np.array([3, 7, 7, 2], dtype=np.int32)
    intensity = np.array([1.0, 2.0, 6.0, 5.0])
    res = voxel_grid(pts, 0.01, fields={"normals": normals, "label": label, "intensity": intensity})
    n0 = np.array([0, 1, 2.0]) / np.sqrt(5)
    np.testing.assert_allclose(res.fields["normals"], [n0, [1, 0, 0]])
    assert res.fields["label"].tolist() == [7, 2] and res.fields["label"].dtype == np.int32
    np.testing.assert_allclose(res.fields["intensity"], [3.0, 5.0])
    # names of a Cloud's fields work too, and to_cloud carries them
    cloud = Cloud(pts, {"label": label})
    out = voxel_grid(cloud, 0.01, fields=["label"]).to_cloud()
    assert out.fields["label"].tolist() == [7, 2] and len(out) == 2


def test_voxel_grid_field_errors():
    pts = np.zeros((4, 3))
    with pytest.raises(InvalidParameterError, match="expected one per input point"):
        voxel_grid(pts, 0.01, fields={"x": np.zeros(3)})
    with pytest.raises(InvalidParameterError, match="not fields of the input cloud"):
        voxel_grid(pts, 0.01, fields=["rgb"])


@pytest.mark.parametrize("leaf", [0, -0.01, np.nan, np.inf, "a"])
def test_voxel_grid_rejects_bad_leaf(leaf):
    with pytest.raises(InvalidParameterError, match="leaf_size"):
        voxel_grid(np.zeros((3, 3)), leaf)


def test_voxel_grid_bad_min_points_and_params_dataclass():
    with pytest.raises(InvalidParameterError, match="min_points_per_voxel must be an integer >= 1"):
        voxel_grid(np.zeros((3, 3)), 0.01, min_points_per_voxel=0)
    assert VoxelGridParams().leaf_size == 0.005
    with pytest.raises(InvalidParameterError, match="leaf_size"):
        VoxelGridParams(leaf_size=-1.0)


def test_voxel_grid_overflow_is_a_clear_error():
    pts = np.array([[-1e3, -1e3, -1e3], [1e3, 1e3, 1e3]]) / 10  # 200 m extent
    with pytest.raises(InvalidParameterError, match="too small for the cloud's extent"):
        voxel_grid(pts, 1e-6)


def test_voxel_grid_bad_input_is_typed():
    with pytest.raises(EmptyCloudError):
        voxel_grid(np.full((4, 3), np.nan), 0.01)
    with pytest.raises(InvalidCloudError):
        voxel_grid(np.array([[0, 0, np.inf]]), 0.01)
    with pytest.raises(InvalidCloudError, match="transpose"):
        voxel_grid(np.zeros((3, 7)), 0.01)


def test_packed_sort_and_argsort_grouping_agree(monkeypatch):
    rng = np.random.default_rng(3)
    pts = rng.normal(scale=0.1, size=(5000, 3))
    packed = voxel_grid(pts, 0.01, return_inverse=True)
    monkeypatch.setattr(filters, "_PACK_BITS", 0)  # forces the argsort path
    sort = voxel_grid(pts, 0.01, return_inverse=True)
    np.testing.assert_array_equal(packed.points, sort.points)
    np.testing.assert_array_equal(packed.counts, sort.counts)
    np.testing.assert_array_equal(packed.inverse, sort.inverse)


def test_centroid_pushed_over_a_face_by_rounding_is_snapped_back():
    leaf = 0.1
    pts = np.tile([0.7, 0.05, 0.05], (6, 1))  # floor(0.7 / 0.1) == 6 in floats
    naive = 0.0
    for x in pts[:, 0]:  # the sequential float sum a bincount does
        naive += x
    assert np.floor(naive / 6 / leaf) == 7  # the plain mean crosses the face: the case under test
    res = voxel_grid(pts, leaf)
    assert np.floor(res.points[0, 0] / leaf) == 6
    assert abs(res.points[0, 0] - 0.7) < 1e-15
    np.testing.assert_array_equal(voxel_grid(res.points, leaf).points, res.points)


# -- voxel grid: properties ------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(points_st, leaf_st)
def test_voxel_centroid_lies_in_its_voxel_and_counts_sum(pts, leaf):
    res = voxel_grid(pts, leaf, return_inverse=True)
    assert res.counts.sum() == len(pts)
    member_voxel = np.floor(pts / leaf)
    centroid_voxel = np.floor(res.points / leaf)
    np.testing.assert_array_equal(centroid_voxel[res.inverse], member_voxel)
    assert len(np.unique(centroid_voxel, axis=0)) == len(res.points)  # one centroid per voxel


@settings(max_examples=60, deadline=None)
@given(points_st, leaf_st)
def test_voxel_grid_is_idempotent(pts, leaf):
    once = voxel_grid(pts, leaf)
    twice = voxel_grid(once.points, leaf)
    np.testing.assert_array_equal(twice.points, once.points)
    assert (twice.counts == 1).all()


@settings(max_examples=40, deadline=None)
@given(points_st, leaf_st, st.randoms(use_true_random=False))
def test_voxel_grid_ignores_point_order(pts, leaf, rnd):
    perm = np.array(rnd.sample(range(len(pts)), len(pts)))
    a = voxel_grid(pts, leaf)
    b = voxel_grid(pts[perm], leaf)
    np.testing.assert_array_equal(a.counts, b.counts)
    np.testing.assert_allclose(a.points, b.points, rtol=0, atol=1e-12)


# -- outlier removal ------------------------------------------------------------------------------
def test_statistical_outlier_removal_matches_pcl_definition():
    rng = np.random.default_rng(0)
    pts = np.vstack([rng.normal(scale=0.01, size=(300, 3)), rng.uniform(-0.5, 0.5, size=(10, 3))])
    mask = statistical_outlier_removal(pts, k=10, std_ratio=1.0)
    np.testing.assert_array_equal(mask, _sor_reference(pts, 10, 1.0))
    assert not mask[300:].any() and mask[:300].mean() > 0.8


def test_statistical_outlier_removal_keeps_nan_rows_and_validates():
    pts = np.vstack([np.random.default_rng(1).normal(size=(50, 3)) * 0.01, [[np.nan] * 3]])
    mask = statistical_outlier_removal(pts, k=5)
    assert mask.shape == (51,) and not mask[-1]
    with pytest.raises(InvalidParameterError, match="std_ratio must be finite and >= 0"):
        statistical_outlier_removal(pts, std_ratio=-1)
    with pytest.raises(InvalidParameterError, match="k must be an integer >= 1"):
        statistical_outlier_removal(pts, k=0)
    with pytest.raises(EmptyCloudError, match="at least 21"):
        statistical_outlier_removal(pts[:10], k=20)


def test_radius_outlier_removal_counts_other_points():
    pts = np.array([[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0], [1.0, 1, 1], [np.nan, 0, 0]])
    # neighbours within 1.5 cm (self excluded): 1, 2, 1, 0
    assert radius_outlier_removal(pts, 0.015, 1).tolist() == [True, True, True, False, False]
    assert radius_outlier_removal(pts, 0.015, 2).tolist() == [False, True, False, False, False]
    assert radius_outlier_removal(pts, 0.015, 0).tolist() == [True, True, True, True, False]
    with pytest.raises(InvalidParameterError, match="radius must be finite and > 0"):
        radius_outlier_removal(pts, 0.0, 1)
    with pytest.raises(InvalidParameterError, match="min_neighbors"):
        radius_outlier_removal(pts, 0.1, -1)


@pytest.mark.parametrize(
    "extent, leaf",
    [(10.0, 1e-3), (0.05, 1e-7)],  # 1e12 cells (int64 keys from floats), 1.25e17 cells (> 2**53: integer keys)
)
def test_voxel_grid_huge_grids_use_int64_keys(extent, leaf):
    rng = np.random.default_rng(5)
    pts = np.vstack([rng.uniform(0, extent, (200, 3)), [[0.0, 0, 0], [extent] * 3]])
    pts = np.vstack([pts, pts[:50] + leaf / 10])  # some voxels with several points
    res = voxel_grid(pts, leaf)
    ref = _voxel_reference(pts, leaf)
    assert len(res.points) == len(ref) < len(pts)
    got = {tuple(np.floor(c / leaf).astype(int)): c for c in res.points}
    for key, c in ref.items():
        np.testing.assert_allclose(got[key], c, rtol=0, atol=1e-15)


def test_statistical_outlier_removal_scipy_fallback_agrees(monkeypatch):
    rng = np.random.default_rng(2)
    pts = np.vstack([rng.normal(scale=0.01, size=(200, 3)), rng.uniform(-0.3, 0.3, size=(8, 3))])
    fast = statistical_outlier_removal(pts, k=8)
    monkeypatch.setattr(filters, "_PyKDTree", None)
    np.testing.assert_array_equal(statistical_outlier_removal(pts, k=8), fast)
    np.testing.assert_array_equal(fast, _sor_reference(pts, 8, 1.0))


def test_parallel_sort_of_distinct_keys_equals_one_sort(monkeypatch):
    from graspkit.cloud import _split, filters

    monkeypatch.setattr(_split, "n_workers", lambda: 2)
    monkeypatch.setattr(filters, "n_workers", lambda: 2)
    keys = np.random.default_rng(0).permutation(200_000).astype(np.int64) * 7 - 3
    got = keys.copy()
    filters._sort_unique(got)
    assert np.array_equal(got, np.sort(keys))
    small = keys[:100].copy()
    filters._sort_unique(small)
    assert np.array_equal(small, np.sort(keys[:100]))
