"""Euclidean clusters and connected components (graspkit.cloud.segment)."""

import numpy as np
import pytest

from graspkit.cloud import segment
from graspkit.cloud.segment import component_labels, euclidean_clusters, largest_component


def _blobs(sizes, gap=0.2, seed=0):
    rng = np.random.default_rng(seed)
    pts = np.concatenate([np.array([i * gap, 0.0, 0.0]) + rng.uniform(-0.01, 0.01, (n, 3))
                          for i, n in enumerate(sizes)])
    return pts, np.repeat(np.arange(len(sizes)), sizes)


def test_euclidean_clusters_rank_by_size_and_drop_small():
    pts, truth = _blobs([30, 80, 10])
    lab = euclidean_clusters(pts, 0.02)
    assert (lab[truth == 1] == 0).all() and (lab[truth == 0] == 1).all() and (lab[truth == 2] == 2).all()
    lab = euclidean_clusters(pts, 0.02, min_points=20)
    assert (lab[truth == 2] == -1).all() and (lab[truth != 2] >= 0).all()
    assert euclidean_clusters(np.zeros((0, 3)), 0.02).shape == (0,)


def test_euclidean_clusters_link_is_exact_at_tolerance():
    pts = np.array([[0.0, 0, 0], [0.0199, 0, 0], [0.0401, 0, 0]])
    lab = euclidean_clusters(pts, 0.02)
    assert lab[0] == lab[1] != lab[2]


def test_component_labels_grid_and_knn_agree_on_separated_pieces(monkeypatch):
    pts, truth = _blobs([50, 40, 60], gap=0.3, seed=2)
    grid = component_labels(pts, 0.02)
    monkeypatch.setattr(segment, "MAX_LABEL_CELLS", 0)  # force the kNN graph
    knn = component_labels(pts, 0.02)
    for lab in (grid, knn):
        for j in range(3):
            assert len(np.unique(lab[truth == j])) == 1
        assert len(np.unique(lab)) == 3


def test_largest_component_keeps_subset_order():
    pts, truth = _blobs([30, 80, 10], seed=4)
    idx = np.arange(len(pts))[::-1].copy()
    out = largest_component(pts, idx, 0.02)
    assert set(out) == set(np.flatnonzero(truth == 1))
    assert (np.diff(out) < 0).all()  # a subsequence of the reversed idx
    np.testing.assert_array_equal(largest_component(pts, idx, 0.0), idx)
    np.testing.assert_array_equal(largest_component(pts, idx[:2], 0.02), idx[:2])


@pytest.mark.parametrize("tol", [0.01, 0.03])
def test_component_labels_never_link_far_points(tol):
    pts = np.array([[0.0, 0, 0], [2 * tol, 0, 0]])  # farther than sqrt(3) tol
    lab = component_labels(pts, tol)
    assert lab[0] != lab[1]
