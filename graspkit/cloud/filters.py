"""Point-cloud filters: finite mask, crop box, voxel grid, statistical and radius outlier removal.

Every function is vectorised (no Python loop per point or per voxel).  Mask functions
(:func:`finite_mask`, :func:`crop_box`, :func:`statistical_outlier_removal`,
:func:`radius_outlier_removal`) return one boolean per *input row*, NaN rows included (they are
``False``), so a mask indexes an organized cloud's points and fields alike.  :func:`voxel_grid`
drops the NaN rows, as PCL's ``VoxelGrid`` does, and reports them as ``-1`` in ``inverse``.

References
----------
Thesis section 3.1.3 (CNA, step 1: "downsample it using a voxel grid ... all the points present
will be approximated with their centroid"); PCL ``VoxelGrid``, ``StatisticalOutlierRemoval`` and
``RadiusOutlierRemoval``, whose semantics these functions follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, NamedTuple, Sequence

import numpy as np
from scipy.spatial import cKDTree

try:  # k-nearest-neighbour queries: pykdtree (OpenMP) when installed, else scipy's cKDTree
    from pykdtree.kdtree import KDTree as _PyKDTree
except ImportError:  # pragma: no cover - pykdtree is a runtime dependency; the fallback is tested
    _PyKDTree = None

from .._validate import check_int, check_positive
from ._split import n_workers, run_parallel
from ..errors import InvalidParameterError
from .types import MM_WARN_THRESHOLD_M, Cloud, PointsLike, _check_array, _raw_array, as_points

__all__ = [
    "VoxelGridParams",
    "VoxelResult",
    "finite_mask",
    "crop_box",
    "voxel_grid",
    "voxel_downsample",
    "statistical_outlier_removal",
    "radius_outlier_removal",
]

#: Largest number of grid cells (product of the three extents in leaves) whose linear index fits
#: comfortably in an int64 key.
_MAX_CELLS = 2**62

#: Grouping strategy, measured on the 192k finite points of the ARC'17 frame at 5 mm (best of
#: 40, 2 loaded cores): sorting ``key << 32 | row`` packed in one int64 1.6 ms, ``np.argsort``
#: 2.2 ms (int32 keys) to 2.9 ms (int64), ``np.unique(return_inverse=True)`` 4.3 ms, a key ->
#: voxel lookup table over the 5.5M cells 1.9-25 ms (page faults), a dense ``bincount`` over
#: all cells 25 ms.  The packed sort is used when keys fit in 31 bits, argsort otherwise.
_PACK_BITS = 32

#: Fewest points for which the voxel grid's sort and centroid sums run on several cores (below,
#: one core is quicker).
_PARALLEL_SORT_MIN = 65_536


# -- parameters ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class VoxelGridParams:
    """Parameters of the voxel-grid downsampling (thesis CNA step 1).

    Parameters
    ----------
    leaf_size : float
        Voxel edge in metres, > 0.  The thesis does not print its leaf size; 5 mm keeps the
        detail a suction cup or a finger pad needs (both are > 1 cm) while shrinking a 300k-point
        frame about five-fold.
    min_points_per_voxel : int
        Voxels with fewer points are dropped (PCL ``setMinimumPointsNumberPerVoxel``), >= 1.
    """

    leaf_size: float = 0.005
    min_points_per_voxel: int = 1

    def __post_init__(self) -> None:
        check_positive("leaf_size", self.leaf_size, "m")
        check_int("min_points_per_voxel", self.min_points_per_voxel, 1)


class VoxelResult(NamedTuple):
    """Result of :func:`voxel_grid`.

    Attributes
    ----------
    points : (M, 3) float64
        Centroid of each occupied voxel, in metres, ordered by the voxel's linear index
        (x fastest, then y, then z), so the order does not depend on the input order.
    counts : (M,) int64
        Number of input points in each voxel.
    fields : dict of str to (M, ...) arrays
        Per-voxel means of the requested per-point fields (``"normals"`` re-normalised to unit
        length; integer fields take the most frequent value instead of the mean).
    inverse : (N,) int64 or None
        Voxel index of every input row (``-1`` for NaN rows and for points in voxels dropped by
        ``min_points_per_voxel``); None unless ``return_inverse=True``.
    """

    points: np.ndarray
    counts: np.ndarray
    fields: dict
    inverse: np.ndarray | None = None

    def to_cloud(self) -> Cloud:
        """The downsampled cloud with its averaged fields."""
        return Cloud(self.points, dict(self.fields))


def _prepare(points: PointsLike, name: str = "points", min_points: int = 1):
    """Validate points-like input once.

    Returns
    -------
    raw : (N, 3) float64
        All input rows, NaN rows kept.
    mask : (N,) bool or None
        Finite rows, or None when every row is finite (the common case: no copy is made).
    pts : (M, 3) float64
        The finite rows (``raw`` itself when ``mask`` is None), ``M >= min_points``.
    """
    raw = _check_array(_raw_array(points)[0], name, min_points)  # shape, dtype, inf
    # min and max propagate NaN: both finite means every coordinate is (the common case: two
    # passes without allocation, no copy; 2.5x faster than isfinite().all() plus the extent)
    lo, hi = (float(raw.min()), float(raw.max())) if raw.size else (0.0, 0.0)
    if np.isfinite(lo) and np.isfinite(hi):
        mask, pts = None, np.ascontiguousarray(raw)
    else:
        fin = np.isfinite(raw)
        # 3x faster than fin.all(axis=1); np.compress is 4x faster than raw[mask] here
        mask = fin[:, 0] & fin[:, 1] & fin[:, 2]
        pts = np.compress(mask, raw, axis=0)
        lo, hi = (float(pts.min()), float(pts.max())) if len(pts) else (0.0, 0.0)
    if len(pts) < min_points or max(hi, -lo) > MM_WARN_THRESHOLD_M:
        as_points(pts if len(pts) else raw, name=name, min_points=min_points)  # standard error / warning
    return raw, mask, pts


def _expand_mask(inner: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """Scatter a mask over the finite rows back to all rows (NaN rows False)."""
    if mask is None:
        return inner
    out = np.zeros(len(mask), dtype=bool)
    out[mask] = inner
    return out


def _knn(pts: np.ndarray, k: int, distance_upper_bound: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Distances and indices of the ``k`` nearest neighbours of every point (itself included).

    Parameters
    ----------
    pts : (N, 3) float64, C-contiguous, finite
    k : int
        ``1 <= k <= N``.
    distance_upper_bound : float, optional
        Neighbours farther than this are reported as index ``N``, distance ``inf``.

    Returns
    -------
    dist : (N, k) float64
    idx : (N, k) intp

    Notes
    -----
    Unbounded queries use pykdtree's OpenMP kd-tree when it is installed: on this machine it
    is 1.3-1.8x faster than ``cKDTree.query(workers=-1)`` (30k ARC points, k = 20, tree
    construction included, alternated 40 times: best 48 ms against 71 ms, median 101 ms against
    156 ms), which is what brings normal estimation near Open3D; results are identical up to the
    order of equidistant neighbours.  Bounded queries use cKDTree, whose pruning by the bound
    makes it the faster of the two there (k = 30 within 1 cm: best 54 ms against 61 ms).
    """
    n = len(pts)
    if _PyKDTree is not None and distance_upper_bound is None:
        dist, idx = _PyKDTree(pts).query(pts, k=k)
        return dist.reshape(n, k), idx.reshape(n, k).astype(np.intp)
    bound = np.inf if distance_upper_bound is None else float(distance_upper_bound)
    dist, idx = cKDTree(pts).query(pts, k=k, distance_upper_bound=bound, workers=-1)
    return dist.reshape(n, k), idx.reshape(n, k).astype(np.intp, copy=False)


def _knn_tree(pts: np.ndarray):
    """The k-NN tree :func:`_knn` uses over ``pts`` (pykdtree's when installed, else cKDTree)."""
    return _PyKDTree(pts) if _PyKDTree is not None else cKDTree(pts)


def _knn_query(tree, query: np.ndarray, k: int) -> np.ndarray:
    """Indices (M, k) intp of the ``k`` nearest points of ``tree`` to each row of ``query``.

    The same neighbours, in the same order, as :func:`_knn` over the tree's points; one thread
    per call for cKDTree (callers split the rows over threads themselves).
    """
    m = len(query)
    if isinstance(tree, cKDTree):
        idx = tree.query(query, k=k, workers=1)[1]
    else:
        idx = tree.query(query, k=k, sqr_dists=True)[1]
    return idx.reshape(m, k).astype(np.intp, copy=False)


# -- masks ---------------------------------------------------------------------------------------
def finite_mask(points: PointsLike) -> np.ndarray:
    """Rows whose three coordinates are finite.

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Raw points; NaN (and inf) rows are allowed here, they are what this function finds.

    Returns
    -------
    (N,) bool
        True where the row is finite; one entry per input row.

    References
    ----------
    PCL ``removeNaNFromPointCloud``; organized sensor clouds (thesis section 3.1).
    """
    raw = _raw_array(points)[0]
    try:
        raw = np.asarray(raw)
    except Exception:  # ragged input: _check_array raises the typed error
        pass
    if isinstance(raw, np.ndarray) and raw.dtype.kind == "f" and np.isinf(raw).any():
        raw = np.where(np.isinf(raw), np.nan, raw)  # inf is "not finite" here, not an error
    arr = _check_array(raw, "points", 0)
    return np.isfinite(arr).all(axis=1)


def crop_box(points: PointsLike, lower: Sequence[float], upper: Sequence[float]) -> np.ndarray:
    """Rows inside the axis-aligned box ``lower <= p <= upper`` (inclusive).

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Points in metres; NaN rows are kept and come out False.
    lower, upper : (3,) float
        Box corners in metres, ``lower <= upper`` on every axis.

    Returns
    -------
    (N,) bool
        True inside the box, one entry per input row.

    References
    ----------
    PCL ``CropBox`` / the workspace crop of the thesis vision pipeline (section 3.1).
    """
    lo = _check_corner("lower", lower)
    hi = _check_corner("upper", upper)
    if np.any(lo > hi):
        raise InvalidParameterError(f"crop_box needs lower <= upper on every axis, got lower={lo}, upper={hi}")
    raw = _check_array(_raw_array(points)[0], "points", 1)
    with np.errstate(invalid="ignore"):
        return ((raw >= lo) & (raw <= hi)).all(axis=1)  # NaN compares False


def _check_corner(name: str, value: Sequence[float]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be 3 numbers (metres), got {value!r}") from None
    if arr.shape != (3,) or np.isnan(arr).any():
        raise InvalidParameterError(f"{name} must be 3 numbers (metres, +-inf allowed), got {value!r}")
    return arr


# -- voxel grid ----------------------------------------------------------------------------------
def _voxel_keys(pts: np.ndarray, leaf: float):
    """Linear voxel key of every point.

    The grid is anchored at the origin, as in PCL: voxel ``(i, j, k)`` holds the points with
    ``floor(p / leaf) == (i, j, k)``.  Keys ``i' + nx (j' + ny k')`` use the indices relative to
    the smallest occupied voxel; int32 when the grid has fewer than 2**31 cells, else int64.

    Returns
    -------
    key : (N,) int32 or int64
    lo_f : (3,) float64
        Index of the smallest occupied voxel on each axis.
    dims : (3,) int64
        Grid size in voxels.
    """
    # one contiguous column at a time: reductions over axis 0 of an (N, 3) array are ~8x slower,
    # and min(floor(p / leaf)) == floor(min(p) / leaf) since the map is monotonic
    cols = []
    for axis in range(3):
        col = pts[:, axis] / leaf
        np.floor(col, out=col)
        cols.append(col)
    lo_f = np.array([c.min() for c in cols])
    dims_f = np.array([c.max() for c in cols]) - lo_f + 1.0
    n_cells = float(np.prod(dims_f))
    if not np.isfinite(dims_f).all() or n_cells >= _MAX_CELLS:
        ext = [float(pts[:, a].max() - pts[:, a].min()) for a in range(3)]
        raise InvalidParameterError(
            f"leaf_size={leaf!r} m is too small for the cloud's extent {ext} m: the grid would "
            f"have {n_cells:.3g} voxels, more than an int64 key can index ({_MAX_CELLS:.3g}); "
            "use a larger leaf_size or crop the cloud first"
        )
    dims = dims_f.astype(np.int64)
    if n_cells < 2.0**53:  # float arithmetic on integers is exact below 2**53
        key = cols[2] - lo_f[2]
        key *= dims_f[1]
        key += cols[1]
        key -= lo_f[1]
        key *= dims_f[0]
        key += cols[0]
        key -= lo_f[0]
        return key.astype(np.int32 if n_cells < 2.0**31 else np.int64), lo_f, dims
    ijk = [(c - lo_f[a]).astype(np.int64) for a, c in enumerate(cols)]
    return ijk[0] + dims[0] * (ijk[1] + dims[1] * ijk[2]), lo_f, dims


def _sort_unique(a: np.ndarray) -> None:
    """Sort distinct int64 values in place, the two halves on two cores for large arrays.

    Each half is sorted in its own thread, then timsort (``kind="stable"``) merges the two
    ascending runs in one linear pass.  The values are distinct, so the result is the one
    ``a.sort()`` gives.  Measured on the 192k packed keys of the ARC'17 frame: the merge takes
    0.22 ms against 2.5 ms for the whole sort on one core.
    """
    n = len(a)
    if n < _PARALLEL_SORT_MIN or n_workers() == 1:
        a.sort()
        return
    half = n // 2
    run_parallel(lambda part: part.sort(), [a[:half], a[half:]])
    a.sort(kind="stable")


def _group(key: np.ndarray):
    """Voxel number (ordered by key) of every point, the occupied keys and their counts."""
    n = len(key)
    if key.dtype == np.int32 and n < 2**_PACK_BITS:
        # argsort by one plain sort of (key, row) packed in an int64: ~1.5x faster than argsort
        packed = key.astype(np.int64)
        packed <<= _PACK_BITS
        packed |= np.arange(n, dtype=np.int64)
        _sort_unique(packed)
        order = packed & ((1 << _PACK_BITS) - 1)
        packed >>= _PACK_BITS
        skey = packed
    else:
        order = np.argsort(key)
        skey = key[order]
    first = np.empty(n, dtype=bool)
    first[0] = True
    np.not_equal(skey[1:], skey[:-1], out=first[1:])
    starts = np.flatnonzero(first)
    inverse = np.empty(n, dtype=np.intp)
    inverse[order] = np.cumsum(first) - 1
    return inverse, skey[starts].astype(np.int64), np.diff(np.append(starts, n))


def _snap_into_voxels(cent: np.ndarray, expected: np.ndarray, leaf: float) -> np.ndarray:
    """Move centroids that rounding pushed across a voxel face back inside (a few ulps).

    The mean of points of one voxel lies in that voxel in exact arithmetic, but a float sum
    divided by a count can land an ulp past the face.  Such coordinates are put on the face
    and stepped inwards until ``floor(c / leaf)`` names the voxel again, which makes the voxel
    grid exactly idempotent.
    """
    got = np.floor(cent / leaf)
    bad = got != expected
    if not bad.any():
        return cent
    above = bad & (got > expected)
    below = bad & (got < expected)
    cent = cent.copy()
    cent[above] = (expected[above] + 1.0) * leaf
    cent[below] = expected[below] * leaf
    for _ in range(64):  # bounded: a face is within a few ulps of (i + 1) * leaf
        got = np.floor(cent / leaf)
        up = got < expected
        down = got > expected
        if not (up.any() or down.any()):
            break
        cent[up] = np.nextafter(cent[up], np.inf)
        cent[down] = np.nextafter(cent[down], -np.inf)
    return cent


def _resolve_fields(points: PointsLike, fields, n_rows: int) -> dict[str, np.ndarray]:
    if fields is None:
        return {}
    if isinstance(fields, str):
        fields = [fields]
    if not isinstance(fields, Mapping):
        names = list(fields)
        source = points.fields if isinstance(points, Cloud) else {}
        missing = [f for f in names if f not in source]
        if missing:
            raise InvalidParameterError(
                f"fields {missing} are not fields of the input cloud; available: {sorted(source)} "
                "(pass a dict of per-point arrays to average other data)"
            )
        fields = {f: source[f] for f in names}
    out = {}
    for name, arr in fields.items():
        arr = np.asarray(arr)
        if arr.ndim == 0 or arr.shape[0] != n_rows:
            rows = arr.shape[0] if arr.ndim else 0
            raise InvalidParameterError(f"field {name!r} has {rows} rows, expected one per input point ({n_rows})")
        if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
            raise InvalidParameterError(f"field {name!r} must be numeric, got dtype {arr.dtype}")
        out[str(name)] = arr
    return out


def _reduce_field(name: str, arr: np.ndarray, inv: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Per-voxel mean (float fields) or most frequent value (integer / bool fields)."""
    m = len(counts)
    flat = arr.reshape(len(arr), -1)
    if np.issubdtype(arr.dtype, np.floating):
        out = np.empty((m, flat.shape[1]), dtype=np.float64)
        for c in range(flat.shape[1]):  # loop over columns, not points
            out[:, c] = np.bincount(inv, weights=flat[:, c], minlength=m)
        out /= counts[:, None]
        if name == "normals" and out.shape[1] == 3:
            norm = np.linalg.norm(out, axis=1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                out = np.where(norm > 1e-12, out / norm, np.nan)
        return out.reshape((m,) + arr.shape[1:])
    # integer-like: the mode per voxel and column, via a lexicographic sort of (voxel, value)
    out = np.empty((m, flat.shape[1]), dtype=arr.dtype)
    for c in range(flat.shape[1]):
        col = flat[:, c]
        order = np.lexsort((col, inv))
        v, x = inv[order], col[order]
        starts = np.flatnonzero(np.r_[True, (v[1:] != v[:-1]) | (x[1:] != x[:-1])])
        run = np.diff(np.r_[starts, len(v)])
        # best run per voxel: sort runs by (voxel, run length) and keep each voxel's last
        pick = np.lexsort((run, v[starts]))
        last = np.r_[v[starts][pick][1:] != v[starts][pick][:-1], True]
        chosen = starts[pick][last]
        out[v[chosen], c] = x[chosen]
    return out.reshape((m,) + arr.shape[1:])


def voxel_grid(
    points: PointsLike,
    leaf_size: float = 0.005,
    *,
    fields: Mapping[str, np.ndarray] | Sequence[str] | None = None,
    return_inverse: bool = False,
    min_points_per_voxel: int = 1,
) -> VoxelResult:
    """Replace the points of each occupied voxel by their centroid (PCL ``VoxelGrid``).

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Points in metres.  NaN rows are skipped (``inverse`` is -1 there).
    leaf_size : float
        Voxel edge in metres, > 0 (default 5 mm, see :class:`VoxelGridParams`).
    fields : dict of str to (N, ...) arrays, or names of fields of a Cloud input, optional
        Per-point data to average per voxel, one row per input row (NaN rows included).
        A ``"normals"`` field is re-normalised; integer fields (labels) take the mode.
    return_inverse : bool
        Also return the voxel index of every input row.
    min_points_per_voxel : int
        Drop voxels with fewer points (>= 1).

    Returns
    -------
    VoxelResult
        ``points`` (M, 3) centroids ordered by voxel index, ``counts`` (M,), ``fields`` and
        ``inverse`` (N,) or None.

    Notes
    -----
    As in PCL, voxel ``(i, j, k)`` is ``floor(p / leaf) == (i, j, k)``: the grid is anchored at
    the origin, and the indices are offset by the smallest occupied voxel only to form one integer
    key (``floor((p - min) / leaf)`` up to that anchoring; int32 when the grid allows, int64
    otherwise).  Anchoring at the origin rather than
    at the cloud's minimum keeps voxel faces fixed between calls, which is what makes the filter
    idempotent: each centroid lies in its own voxel (rounding that pushes a centroid an ulp over
    a face is corrected), so a second pass at the same leaf maps every centroid to its own voxel
    and returns the same points.  A grid too fine for the cloud's extent to index with int64
    raises :class:`~graspkit.errors.InvalidParameterError`.

    References
    ----------
    Thesis section 3.1.3, CNA step 1 (voxel-grid downsampling to the centroid of each voxel);
    PCL ``pcl::VoxelGrid``.
    """
    leaf = check_positive("leaf_size", leaf_size, "m")
    min_pts = check_int("min_points_per_voxel", min_points_per_voxel, 1)
    raw, mask, pts = _prepare(points)
    field_arrays = _resolve_fields(points, fields, len(raw))

    key, lo_f, dims = _voxel_keys(pts, leaf)
    inv, keys, counts = _group(key)
    if min_pts > 1:
        keep = counts >= min_pts
        remap = np.full(len(counts), -1, dtype=np.int64)
        remap[keep] = np.arange(int(keep.sum()))
        inv = remap[inv]
        keys, counts = keys[keep], counts[keep]
    m = len(counts)
    used = inv >= 0 if min_pts > 1 else slice(None)
    inv_used = inv[used]

    cent = np.empty((m, 3), dtype=np.float64)

    def axis_sums(axis: int) -> None:  # three bincounts, one per coordinate (on the cores when large)
        cent[:, axis] = np.bincount(inv_used, weights=pts[used, axis], minlength=m)

    if len(inv_used) >= _PARALLEL_SORT_MIN:
        run_parallel(axis_sums, [0, 1, 2])
    else:
        for axis in range(3):
            axis_sums(axis)
    cent /= counts[:, None]
    # voxel coordinates of each output voxel, decoded from its key
    ijk = np.empty((m, 3), dtype=np.float64)
    ijk[:, 0] = keys % dims[0]
    ijk[:, 1] = (keys // dims[0]) % dims[1]
    ijk[:, 2] = keys // (dims[0] * dims[1])
    cent = _snap_into_voxels(cent, ijk + lo_f, leaf)

    out_fields = {}
    if field_arrays:
        rows = mask if mask is not None else slice(None)
        for name, arr in field_arrays.items():
            vals = arr[rows][used]
            out_fields[name] = _reduce_field(name, vals, inv_used, counts)

    inverse = None
    if return_inverse:
        inverse = inv if mask is None else np.full(len(raw), -1, dtype=np.int64)
        if mask is not None:
            inverse[mask] = inv
    return VoxelResult(cent, counts.astype(np.int64, copy=False), out_fields, inverse)


def voxel_downsample(points: PointsLike, leaf_size: float = 0.005) -> np.ndarray:
    """Voxel-grid centroids only: ``voxel_grid(points, leaf_size).points``.

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Points in metres (NaN rows skipped).
    leaf_size : float
        Voxel edge in metres, > 0.

    Returns
    -------
    (M, 3) float64
        One centroid per occupied voxel.

    References
    ----------
    Thesis section 3.1.3, CNA step 1.
    """
    return voxel_grid(points, leaf_size).points


# -- outlier removal -----------------------------------------------------------------------------
def statistical_outlier_removal(points: PointsLike, k: int = 20, std_ratio: float = 1.0) -> np.ndarray:
    """Inlier mask of PCL's ``StatisticalOutlierRemoval``.

    For every point, the mean distance to its ``k`` nearest neighbours (itself excluded) is
    computed; a point is an outlier when that mean exceeds ``mu + std_ratio * sigma`` of these
    means over the cloud (``sigma`` the sample standard deviation, as PCL computes it).

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Points in metres; at least ``k + 1`` finite ones.  NaN rows come out False.
    k : int
        Neighbours per point (PCL ``setMeanK``), >= 1.
    std_ratio : float
        Multiplier of the standard deviation (PCL ``setStddevMulThresh``), >= 0.

    Returns
    -------
    (N,) bool
        True for inliers, one entry per input row.

    References
    ----------
    PCL ``pcl::StatisticalOutlierRemoval`` (Rusu et al. 2008), used to clean sensor clouds
    before the planners of thesis chapter 3.
    """
    k = check_int("k", k, 1)
    try:
        ratio = float(std_ratio)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"std_ratio must be a number >= 0, got {std_ratio!r}") from None
    if not np.isfinite(ratio) or ratio < 0:
        raise InvalidParameterError(f"std_ratio must be finite and >= 0, got {std_ratio!r}")
    _, mask, pts = _prepare(points, min_points=k + 1)
    dist, _ = _knn(pts, k + 1)
    mean_d = dist[:, 1:].mean(axis=1)
    mu = mean_d.mean()
    sigma = mean_d.std(ddof=1) if len(mean_d) > 1 else 0.0
    return _expand_mask(mean_d <= mu + ratio * sigma, mask)


def radius_outlier_removal(points: PointsLike, radius: float, min_neighbors: int) -> np.ndarray:
    """Inlier mask of PCL's ``RadiusOutlierRemoval``.

    A point is an inlier when at least ``min_neighbors`` other points lie within ``radius``.

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Points in metres.  NaN rows come out False.
    radius : float
        Search radius in metres, > 0 (PCL ``setRadiusSearch``).
    min_neighbors : int
        Fewest neighbours, the point itself not counted, >= 0 (PCL ``setMinNeighborsInRadius``).

    Returns
    -------
    (N,) bool
        True for inliers, one entry per input row.

    References
    ----------
    PCL ``pcl::RadiusOutlierRemoval``; thesis chapter 3 (cleaning clouds before planning).
    """
    r = check_positive("radius", radius, "m")
    min_nb = check_int("min_neighbors", min_neighbors, 0)
    _, mask, pts = _prepare(points)
    counts = cKDTree(pts).query_ball_point(pts, r, workers=-1, return_length=True)
    return _expand_mask(np.asarray(counts) - 1 >= min_nb, mask)
