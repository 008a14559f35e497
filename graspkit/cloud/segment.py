"""Segmentation of point sets into connected pieces: Euclidean clusters and connected components.

Two notions of "connected", both vectorised:

* :func:`euclidean_clusters` joins points closer than a tolerance exactly (PCL's Euclidean
  cluster extraction): the components of the radius graph, labelled largest first.
* :func:`largest_component` keeps the largest piece of a subset with a cheap approximate link
  (occupied voxels of half the tolerance, 26-connected), for inlier sets of tens of thousands of
  points inside a fitting loop.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["euclidean_clusters", "component_labels", "largest_component", "MAX_LABEL_CELLS"]

#: Largest voxel grid labelled densely by :func:`component_labels`; bigger extents use a kNN graph.
MAX_LABEL_CELLS = 8_000_000


def euclidean_clusters(points: np.ndarray, tolerance: float, min_points: int = 1) -> np.ndarray:
    """Connected components of the graph joining points closer than ``tolerance`` (PCL style).

    Parameters
    ----------
    points : (N, 3) float
        Finite points (m).
    tolerance : float
        Largest distance between neighbours of one cluster (m).
    min_points : int
        Clusters with fewer points get label -1.

    Returns
    -------
    (N,) int
        Cluster label per point, 0 = the largest cluster (ties: the one met first); -1 = too small.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(pts)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(pts).query_pairs(float(tolerance), output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, lab = connected_components(graph, directed=False)
    counts = np.bincount(lab)
    order = np.argsort(-counts, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    out = rank[lab].astype(np.int64)
    out[counts[lab] < min_points] = -1
    return out


def component_labels(points: np.ndarray, tol: float) -> np.ndarray:
    """Approximate connected-component label of each point, pieces linked at about ``tol`` metres.

    The points are binned in cells of ``tol / 2`` and the occupied cells are labelled by
    26-connectivity (``scipy.ndimage.label``): points closer than ``tol / 2`` always link, points
    farther than ``sqrt(3) tol`` never do.  A kNN graph (8 neighbours within ``tol``) is used when
    the grid would have more than :data:`MAX_LABEL_CELLS` cells.

    Parameters
    ----------
    points : (M, 3) float
        Finite points (m), M >= 1.
    tol : float
        Link distance (m), > 0.

    Returns
    -------
    (M,) int
        Labels (arbitrary numbering).
    """
    sub = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    cell = tol / 2
    ijk = np.floor((sub - sub.min(axis=0)) / cell).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    if float(np.prod(dims.astype(float))) <= MAX_LABEL_CELLS:
        occ = np.zeros(tuple(int(d) for d in dims), dtype=bool)
        occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
        lab, _ = ndimage.label(occ, structure=np.ones((3, 3, 3), dtype=bool))
        return lab[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
    m = len(sub)
    dist, nb = cKDTree(sub).query(sub, k=min(8, m), distance_upper_bound=tol)
    ok = np.isfinite(dist)
    rows = np.broadcast_to(np.arange(m)[:, None], dist.shape)[ok]
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, nb[ok])), shape=(m, m))
    return connected_components(graph, directed=False)[1]


def largest_component(points: np.ndarray, idx: np.ndarray, tol: float) -> np.ndarray:
    """The indices ``idx`` of the largest connected piece of ``points[idx]`` (see :func:`component_labels`).

    Parameters
    ----------
    points : (N, 3) float
        All points (m).
    idx : (M,) int
        Indices of the subset to split.
    tol : float
        Link distance (m).  ``tol <= 0`` or fewer than 3 points returns ``idx`` unchanged.

    Returns
    -------
    (K,) int
        A subsequence of ``idx`` (order kept); ties go to the lowest label.
    """
    idx = np.asarray(idx)
    if tol <= 0 or len(idx) < 3:
        return idx
    labels = component_labels(np.asarray(points)[idx], tol)
    return idx[labels == np.bincount(labels).argmax()]
