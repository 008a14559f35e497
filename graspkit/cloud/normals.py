"""Surface normals and curvature by PCA over point neighbourhoods.

For each point, the covariance of its neighbourhood (``k`` nearest neighbours, all neighbours
within a radius, or at most ``max_nn`` of them within a radius) is formed, and the eigenvector of
its smallest eigenvalue is the normal.  Curvature is PCL's *surface variation*
``lambda_min / (lambda_0 + lambda_1 + lambda_2)`` (0 on a plane, 1/3 for an isotropic blob).

Everything is batched: KD-tree queries for blocks of thousands of points, covariances by array
reductions over a ``(rows, k)`` neighbour table (or sparse sums over neighbour pairs for the
ragged radius case), and a closed-form symmetric 3x3 eigen-solve for all rows at once, with
LAPACK (``eigh``) as the fallback for the few nearly degenerate neighbourhoods where the closed
form loses accuracy.  The blocks (k-NN) and two half-clouds (radius pairs) run on the machine's
cores in parallel (:mod:`graspkit.cloud._split`); a k-NN row gets the same bits as in one piece.
The hybrid search (at most ``max_nn`` within a radius) is the radius covariance, replaced by a
``max_nn``-nearest query at just the rows that have more than ``max_nn`` points within the radius.

References
----------
Thesis section 3.1.3 (CNA: "calculates the surface normals closest to the centroid");
PCL ``NormalEstimation`` / ``computePointNormal`` / ``flipNormalTowardsViewpoint``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.spatial import cKDTree

from ..errors import InvalidParameterError
from .._validate import check_int, check_positive
from ._split import row_blocks, run_parallel, split_halves
from .filters import _knn_query, _knn_tree, _prepare
from .types import PointsLike, _check_array, _raw_array

__all__ = ["NormalParams", "estimate_normals", "orient_normals", "knn_normals"]

#: Fewest neighbours (the point included) that define a plane; fewer give NaN normals (as PCL).
MIN_NEIGHBOURS = 3

#: Closed-form eigenvectors are replaced by LAPACK's where the two smallest eigenvalues are
#: closer than this fraction of the largest (there the cross-product construction is
#: ill-conditioned; such neighbourhoods are lines or isotropic blobs, rare on real surfaces).
_GAP_TOL = 1e-3


@dataclass(frozen=True)
class NormalParams:
    """Parameters of normal estimation.

    Parameters
    ----------
    k : int
        Nearest neighbours per point, the point itself included (PCL ``setKSearch``), >= 3.
        Used when ``radius`` is None.
    radius : float or None
        Neighbourhood radius in metres (PCL ``setRadiusSearch``), > 0.  Overrides ``k``.
    max_nn : int or None
        With ``radius``: use at most this many nearest neighbours inside the radius (Open3D's
        hybrid search), >= 3.
    viewpoint : (3,) float or None
        Flip normals to face this point (metres; the sensor origin for a camera-frame cloud).
    orient_to : (3,) float or None
        Instead, flip normals to point along this direction (e.g. ``up``); overrides
        ``viewpoint``.
    """

    k: int = 20
    radius: float | None = None
    max_nn: int | None = None
    viewpoint: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
    orient_to: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        _check_params(self.k, self.radius, self.max_nn)
        if self.viewpoint is not None:
            _check_vec("viewpoint", self.viewpoint)
        if self.orient_to is not None:
            _check_direction(self.orient_to)


def _check_params(k: int, radius: float | None, max_nn: int | None) -> None:
    check_int("k", k, MIN_NEIGHBOURS)
    if radius is not None:
        check_positive("radius", radius, "m")
    if max_nn is not None:
        check_int("max_nn", max_nn, MIN_NEIGHBOURS)
        if radius is None:
            raise InvalidParameterError("max_nn is only used with radius; for k nearest neighbours pass k")


def _check_vec(name: str, value: Sequence[float]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be 3 finite numbers, got {value!r}") from None
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InvalidParameterError(f"{name} must be 3 finite numbers, got {value!r}")
    return arr


def _check_direction(value: Sequence[float]) -> np.ndarray:
    arr = _check_vec("orient_to", value)
    norm = np.linalg.norm(arr)
    if norm < 1e-12:
        raise InvalidParameterError(f"orient_to must be a non-zero direction, got {value!r}")
    return arr / norm


# -- the batched symmetric 3x3 eigen-solve ----------------------------------------------------------
def _smallest_eigvec(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit eigenvector of the smallest eigenvalue and the surface variation, for all points.

    Parameters
    ----------
    c : (6, N) float64
        Covariance entries ``xx, xy, xz, yy, yz, zz`` (any positive scale).

    Returns
    -------
    normals : (N, 3) float64
        Unit vectors (sign arbitrary); NaN where the covariance is zero.
    curvature : (N,) float64
        ``lambda_min / trace`` in [0, 1/3]; NaN where the covariance is zero.

    Notes
    -----
    Eigenvalues by the trigonometric solution of the characteristic cubic (Smith 1961) on the
    matrix scaled to unit largest entry, the eigenvector as the largest cross product of two
    rows of ``A - lambda_min I`` (as PCL's ``eigen33`` and Open3D do), and ``lambda_min``
    refined by the Rayleigh quotient ``n^T A n``.  Rows whose two smallest eigenvalues nearly
    coincide go to ``np.linalg.eigh``.
    """
    n = c.shape[1]
    scale = np.abs(c).max(axis=0)
    zero = ~(scale > 0)  # also catches NaN
    scale = np.where(zero, 1.0, scale)
    a00, a01, a02, a11, a12, a22 = c / scale
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1) / 6.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
        r = np.clip(0.5 * det / (p * p * p), -1.0, 1.0)
    r = np.where(p > 0, r, 1.0)
    phi = np.arccos(r) / 3.0
    lam_max = q + 2.0 * p * np.cos(phi)
    lam_min = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    lam_mid = 3.0 * q - lam_max - lam_min

    # rows of A - lam_min I; the normal is orthogonal to all of them
    d00, d11, d22 = a00 - lam_min, a11 - lam_min, a22 - lam_min
    c01 = np.stack([a01 * a12 - a02 * d11, a02 * a01 - d00 * a12, d00 * d11 - a01 * a01])
    c02 = np.stack([a01 * d22 - a02 * a12, a02 * a02 - d00 * d22, d00 * a12 - a01 * a02])
    c12 = np.stack([d11 * d22 - a12 * a12, a12 * a02 - a01 * d22, a01 * a12 - d11 * a02])
    n01 = np.einsum("ij,ij->j", c01, c01)
    n02 = np.einsum("ij,ij->j", c02, c02)
    n12 = np.einsum("ij,ij->j", c12, c12)
    best = np.where(n01 >= n02, c01, c02)
    nbest = np.maximum(n01, n02)
    best = np.where(n12 > nbest, c12, best)
    nbest = np.maximum(nbest, n12)
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = (best / np.sqrt(nbest)).T

    hard = ~zero & ~((lam_mid - lam_min) > _GAP_TOL * np.abs(lam_max))
    if hard.any():
        idx = np.flatnonzero(hard)
        mats = np.empty((len(idx), 3, 3))
        e = c[:, idx] / scale[idx]
        mats[:, 0, 0], mats[:, 0, 1], mats[:, 0, 2] = e[0], e[1], e[2]
        mats[:, 1, 0], mats[:, 1, 1], mats[:, 1, 2] = e[1], e[3], e[4]
        mats[:, 2, 0], mats[:, 2, 1], mats[:, 2, 2] = e[2], e[4], e[5]
        _, vecs = np.linalg.eigh(mats)
        normals[idx] = vecs[:, :, 0]

    x, y, z = normals[:, 0], normals[:, 1], normals[:, 2]
    rayleigh = a00 * x * x + a11 * y * y + a22 * z * z + 2.0 * (a01 * x * y + a02 * x * z + a12 * y * z)
    with np.errstate(invalid="ignore", divide="ignore"):
        curvature = np.clip(rayleigh / (3.0 * q), 0.0, 1.0 / 3.0)
    normals[zero] = np.nan
    curvature = np.where(zero, np.nan, curvature)
    return normals if n else np.empty((0, 3)), curvature


def smallest_eigvecs(cov: np.ndarray) -> np.ndarray:
    """Unit eigenvector of the smallest eigenvalue of each symmetric 3 x 3 matrix (sign arbitrary).

    The closed form of :func:`estimate_normals` (LAPACK for nearly repeated eigenvalues), in
    place of a batched ``np.linalg.eigh``; an all-zero matrix gives ``(1, 0, 0)``, as ``eigh`` does.

    Parameters
    ----------
    cov : (N, 3, 3) float

    Returns
    -------
    (N, 3) float
    """
    c = np.stack([cov[:, 0, 0], cov[:, 0, 1], cov[:, 0, 2], cov[:, 1, 1], cov[:, 1, 2], cov[:, 2, 2]])
    n, _ = _smallest_eigvec(np.ascontiguousarray(c, dtype=np.float64))
    bad = ~np.isfinite(n).all(axis=1)
    if bad.any():
        n[bad] = (1.0, 0.0, 0.0)
    return n


# -- covariances -----------------------------------------------------------------------------------
_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def _cov_rows(cols: Sequence[np.ndarray], idx: np.ndarray, rows) -> np.ndarray:
    """Covariance entries (6, M) of the query rows ``rows`` over their (M, k) neighbour table.

    ``cols`` are the three coordinate columns of the cloud (contiguous), ``rows`` a slice or
    index array of the query points.  Offsets ``d = p_j - p_i`` from the query point are used,
    and the covariance is ``S2 / k - (S1 / k)(S1 / k)^T`` with ``S1 = sum d``, ``S2 = sum d d^T``:
    offsets are of the neighbourhood's size, so the raw moments do not cancel catastrophically as
    they would on absolute coordinates.  Measured on 30k ARC points, k = 20: 7 ms, against 11 ms
    for centring on the mean first and 85 ms for an ``(N, k, 3)`` einsum.
    """
    m, k = idx.shape
    cnt = np.full(m, float(k))
    offsets, s1 = [], []
    for col in cols:  # per coordinate: contiguous (M, k) tables
        d = col[idx]
        d -= col[rows, None]
        offsets.append(d)
        s1.append(d.sum(axis=1) / cnt)
    c = np.empty((6, m))
    for j, (a, b) in enumerate(_PAIRS):
        np.einsum("ij,ij->i", offsets[a], offsets[b], out=c[j])
        c[j] /= cnt
        c[j] -= s1[a] * s1[b]
    return c


def _columns(pts: np.ndarray) -> list[np.ndarray]:
    return [np.ascontiguousarray(pts[:, axis]) for axis in range(3)]


def _knn_normals(pts: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Normals and curvature over the ``k`` nearest neighbours, in row blocks over the cores.

    One tree; each block of rows goes through its query, covariances and eigen-solve in one
    worker thread, so its (rows, k) tables stay in the cache and both cores work throughout.
    Every row gets the bits it would get in one piece.  Measured on 30k ARC points (k = 20,
    ``benchmarks/bench_normals.py``): the tree query is about three quarters of the work.
    """
    n = len(pts)
    tree = _knn_tree(pts)
    cols = _columns(pts)
    normals, curvature = np.empty((n, 3)), np.empty(n)

    def block(span: tuple[int, int]) -> None:
        rows = slice(*span)
        c = _cov_rows(cols, _knn_query(tree, pts[rows], k), rows)
        normals[rows], curvature[rows] = _smallest_eigvec(c)

    run_parallel(block, row_blocks(n, per_row=k))
    return normals, curvature


def _eig_blocks(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_smallest_eigvec` over column blocks of ``c`` (6, N), spread over the cores."""
    n = c.shape[1]
    normals, curvature = np.empty((n, 3)), np.empty(n)

    def block(span: tuple[int, int]) -> None:
        rows = slice(*span)
        normals[rows], curvature[rows] = _smallest_eigvec(c[:, rows])

    run_parallel(block, row_blocks(n, per_row=16))
    return normals, curvature


def _cov_radius(pts: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Covariance entries (6, N) and counts over all neighbours within ``radius`` (ragged).

    The neighbour pairs ``(i, j)``, ``i < j``, form a sparse adjacency ``A``; the sparse
    products ``(I + A + A^T) X`` with ``X = [1, q, q q^T]`` per point give every neighbourhood's
    count, first and second moments at once, ``q`` being the points relative to the cloud's
    centroid.  The covariance is ``S2 / n - (S1 / n)(S1 / n)^T``; the raw moments cancel about
    ``log10(extent^2 / radius^2)`` digits, leaving ~1e-11 relative accuracy for a 1 m cloud at
    1 cm.  The pair search and the products run as two half-clouds in parallel
    (:func:`split_halves`: the first half with a band of the second one ``radius`` wide keeps the
    pairs across the cut).  Measured on 30k ARC points at 1 cm (334k pairs): 6 ms for the
    products after the pair query, against 30 ms for ``bincount`` scatter-adds.
    """
    n = len(pts)
    q = pts - pts.mean(axis=0)
    moments = np.empty((n, 10))
    moments[:, 0] = 1.0
    moments[:, 1:4] = q
    for c, (a, b) in enumerate(_PAIRS):
        np.multiply(q[:, a], q[:, b], out=moments[:, 4 + c])
    halves = split_halves(pts, radius)
    if halves is None:
        parts = [(None, n)]
    else:
        first, band, second = halves
        parts = [(np.concatenate([first, band]), len(first)), (second, len(second))]

    def pair_sums(part) -> np.ndarray:
        rows, own = part  # pairs with both ends past ``own`` (the band) belong to the other part
        sub = pts if rows is None else pts[rows]
        pairs = cKDTree(sub).query_pairs(radius, output_type="ndarray")
        if own < len(sub):
            pairs = pairs[(pairs[:, 0] < own) | (pairs[:, 1] < own)]
        if rows is not None:
            pairs = rows[pairs]
        adj = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        return adj @ moments + adj.T @ moments

    sums = moments
    for part in run_parallel(pair_sums, parts):
        sums = sums + part
    cnt = sums[:, 0]
    mean = sums[:, 1:4] / cnt[:, None]
    c = np.empty((6, n))
    for jj, (a, b) in enumerate(_PAIRS):
        c[jj] = sums[:, 4 + jj] / cnt - mean[:, a] * mean[:, b]
    return c, cnt


def _cap_neighbours(pts: np.ndarray, cov: np.ndarray, cnt: np.ndarray, max_nn: int) -> None:
    """Where more than ``max_nn`` points lie within the radius, use the ``max_nn`` nearest (in place).

    Those points' ``max_nn`` nearest neighbours all lie within the radius, so an unbounded k-NN
    query of just those rows gives Open3D's hybrid neighbourhood; the other rows keep their
    radius covariance, which is already the hybrid one.  On 30k ARC points at 1 cm, 21 % of the
    points have more than 30 neighbours: querying only them, against a radius-bounded k = 30
    query of every point, costs about a third.
    """
    sat = np.flatnonzero(cnt > max_nn)
    if not len(sat):
        return
    tree = _knn_tree(pts)
    cols = _columns(pts)

    def block(span: tuple[int, int]) -> None:
        rows = sat[span[0]:span[1]]
        cov[:, rows] = _cov_rows(cols, _knn_query(tree, pts[rows], max_nn), rows)

    run_parallel(block, row_blocks(len(sat), per_row=max_nn))
    cnt[sat] = float(max_nn)


# -- public API --------------------------------------------------------------------------------------
def estimate_normals(
    points: PointsLike,
    *,
    k: int = 20,
    radius: float | None = None,
    max_nn: int | None = None,
    viewpoint: Sequence[float] | None = (0.0, 0.0, 0.0),
    orient_to: Sequence[float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and curvature by PCA over each point's neighbourhood (PCL ``NormalEstimation``).

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Points in metres.  NaN rows are skipped for the search and get NaN outputs, so the
        results stay aligned with the input rows (an organized cloud keeps its grid).
    k : int
        Nearest neighbours, the point itself included, >= 3 (used when ``radius`` is None).
        A cloud with fewer finite points than ``k`` uses them all.
    radius : float, optional
        Use every neighbour within this radius in metres instead (> 0).
    max_nn : int, optional
        With ``radius``, at most this many nearest neighbours within it (>= 3).
    viewpoint : (3,) float or None
        Flip each normal to face this point, in metres (PCL ``flipNormalTowardsViewpoint``);
        default the origin, the sensor of a camera-frame cloud.  None: no orientation (the
        sign is then arbitrary).
    orient_to : (3,) float, optional
        Flip normals to point along this direction instead (e.g. ``up`` for a world-frame
        cloud seen from above); overrides ``viewpoint``.

    Returns
    -------
    normals : (N, 3) float64
        Unit normals; NaN for NaN rows and for points with fewer than 3 neighbours.
    curvature : (N,) float64
        Surface variation ``lambda_min / sum(lambda)`` in [0, 1/3]; NaN where normals are NaN.

    Raises
    ------
    InvalidParameterError
        ``k < 3``, ``radius <= 0``, ``max_nn < 3`` (or without ``radius``), a bad
        ``viewpoint``/``orient_to``.

    References
    ----------
    Thesis section 3.1.3 (CNA surface normals); PCL ``pcl::NormalEstimation`` and
    ``pcl::computePointNormal``; Rusu, *Semantic 3D Object Maps*, 2009, section 4.3.
    """
    _check_params(k, radius, max_nn)
    vp = None if viewpoint is None else _check_vec("viewpoint", viewpoint)
    direction = None if orient_to is None else _check_direction(orient_to)
    raw, mask, pts = _prepare(points)
    n = len(pts)
    if radius is None:
        k_eff = min(int(k), n)
        if k_eff < MIN_NEIGHBOURS:
            normals, curvature = _smallest_eigvec(np.zeros((6, n)))
        else:
            normals, curvature = _knn_normals(pts, k_eff)
        cnt = np.full(n, float(k_eff))
    else:
        cov, cnt = _cov_radius(pts, float(radius))
        if max_nn is not None:
            _cap_neighbours(pts, cov, cnt, min(int(max_nn), n))
        normals, curvature = _eig_blocks(cov)
    few = cnt < MIN_NEIGHBOURS
    if few.any():
        normals[few] = np.nan
        curvature[few] = np.nan
    if direction is not None:
        flip = normals @ direction < 0
        normals[flip] *= -1.0
    elif vp is not None:
        flip = np.einsum("ij,ij->i", vp - pts, normals) < 0
        normals[flip] *= -1.0
    if mask is not None:
        full_n = np.full((len(raw), 3), np.nan)
        full_c = np.full(len(raw), np.nan)
        full_n[mask] = normals
        full_c[mask] = curvature
        return full_n, full_c
    return normals, curvature


def orient_normals(normals: np.ndarray, points: PointsLike, viewpoint: Sequence[float]) -> np.ndarray:
    """Flip normals to face a viewpoint: ``n`` becomes ``-n`` where ``(viewpoint - p) . n < 0``.

    Parameters
    ----------
    normals : (N, 3) float
        Normals, one per row of ``points`` (NaN rows stay NaN).
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Their points in metres (NaN rows allowed).
    viewpoint : (3,) float
        The point the normals should face, in metres (e.g. the sensor origin).

    Returns
    -------
    (N, 3) float64
        The oriented normals (a new array).

    References
    ----------
    PCL ``pcl::flipNormalTowardsViewpoint``; thesis section 3.1.3.
    """
    vp = _check_vec("viewpoint", viewpoint)
    pts = _check_array(_raw_array(points)[0], "points", 1)
    nrm = _check_array(normals, "normals", 1)
    if nrm.shape != pts.shape:
        raise InvalidParameterError(
            f"normals must have one row per point: got {nrm.shape[0]} normals for {pts.shape[0]} points"
        )
    with np.errstate(invalid="ignore"):
        flip = np.einsum("ij,ij->i", vp - pts, nrm) < 0
    out = nrm.copy()
    out[flip] *= -1.0
    return out


def knn_normals(tree: cKDTree, points: np.ndarray, k: int, query: np.ndarray | None = None) -> np.ndarray:
    """Unoriented PCA normals over the ``k`` nearest neighbours, at ``points[query]`` (all by default).

    Uses a caller's KD-tree over ``points`` (the same PCA as :func:`estimate_normals`, without
    building a second tree).

    Parameters
    ----------
    tree : cKDTree
        Tree over ``points``.
    points : (N, 3) float
    k : int
        Neighbours per query (capped at N).
    query : (Q,) int, optional
        Rows of ``points`` to estimate at.

    Returns
    -------
    (Q, 3) float
    """
    k = int(min(k, len(points)))
    q = points if query is None else points[query]
    _, idx = tree.query(q, k=k)
    nb = points[idx.reshape(len(q), k)]
    d = nb - nb.mean(axis=1, keepdims=True)
    cov = np.matmul(d.transpose(0, 2, 1), d)
    return smallest_eigvecs(cov)
