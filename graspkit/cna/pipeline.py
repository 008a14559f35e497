"""The Centroid Normals Approach, one function per stage (thesis Figure 3.7).

1. :func:`downsample` -- voxel grid, each voxel replaced by the centroid of its points;
2. :func:`extract_shape` -- the most prominent plane or cylinder, by PROSAC;
3. :func:`shape_centroid` -- the centroid of the extracted shape, on its surface;
4. :func:`near_centroid` and :func:`patch_normals` -- the shape's points within a maximum L2
   distance of the centroid (Eq. 3.8) and their surface normals;
5. :func:`comfortable_frames` -- poses with z = -normal at those points, rolled about z to the
   preassigned comfortable roll;
6. :func:`score_grasps` -- Eq. 3.14 (and the quality terms), best first.

:func:`run_cna` chains them and keeps every intermediate (for :func:`graspkit.cna.plot`);
:func:`plan_cna` is the planner registered as ``"cna"``.  One KD-tree over the downsampled cloud
serves the connectivity filter, the patch fits and the gripper tests.

References
----------
Thesis section 3.1.3 (Figures 3.7-3.9, Eqs. 3.7-3.14), sections 5.2-5.3.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..cloud import filters, sac
from ..cloud.models import CylinderParams, PlaneParams
from ..cloud.types import PointsLike, as_points
from ..errors import InvalidParameterError
from ..grasp import Grasps
from ..grippers import GripperSpec, VACUUM, get_gripper
from ..planners import as_rng, check_up
from ..transforms import pose_from_rt
from . import quality, stow
from .params import CNAParams, DownsampleParams, RollParams, ShapeParams

__all__ = [
    "ShapeFit",
    "CNAResult",
    "downsample",
    "remove_support",
    "extract_shape",
    "shape_centroid",
    "model_normals",
    "knn_normals",
    "refit_cylinder",
    "near_centroid",
    "thin_candidates",
    "patch_normals",
    "default_roll_reference",
    "comfortable_frames",
    "score_grasps",
    "run_cna",
    "plan_cna",
]

_METHOD = "cna"


# ----------------------------------------------------------------------------------------------
# results
# ----------------------------------------------------------------------------------------------
@dataclass
class ShapeFit:
    """The extracted shape.

    Attributes
    ----------
    kind : {"plane", "cylinder"}
    model : PlaneParams or CylinderParams
        From :func:`graspkit.cloud.sac.fit`; a plane's normal is oriented outward.
    inliers : (K,) int
        Indices of the shape's points in the downsampled cloud (largest connected piece).
    support : int
        Inliers usable for the mode (pick: whose model normal is within the tilt limit).
    rms : float
        RMS residual of the inliers (m).
    info : dict
        Per-candidate fit summary (``"plane"`` / ``"cylinder"`` entries for ``shape="auto"``).
    """

    kind: str
    model: Any
    inliers: np.ndarray
    support: int
    rms: float
    info: dict = field(default_factory=dict)


@dataclass
class CNAResult:
    """Every intermediate of one CNA run (what :func:`graspkit.cna.plot` draws).

    Attributes
    ----------
    grasps : Grasps
        The planner's answer, best first.
    points : (N, 3) float
        The downsampled cloud (m).
    shape : ShapeFit or None
    centroid : (3,) float or None
        The shape's centroid on its surface.
    candidates : (M,) int
        Indices (into ``points``) of the points within the Eq. 3.8 distance that were tested.
    candidate_normals : (M, 3) float
        Their patch normals.
    accepted : (M,) bool
        Which candidates passed the gripper and tilt tests.
    params : CNAParams
    timing_ms : dict
    """

    grasps: Grasps
    points: np.ndarray
    shape: ShapeFit | None
    centroid: np.ndarray | None
    candidates: np.ndarray
    candidate_normals: np.ndarray
    accepted: np.ndarray
    params: CNAParams
    timing_ms: dict


# ----------------------------------------------------------------------------------------------
# stage 1: voxel grid
# ----------------------------------------------------------------------------------------------
def downsample(points: PointsLike, params: DownsampleParams = DownsampleParams(), *,
               return_counts: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Voxel-grid downsampling: one centroid per occupied voxel (CNA step 1).

    Parameters
    ----------
    points : (N, 3) float or Cloud
        The item's segment, metres.
    params : DownsampleParams
        ``leaf_size`` in metres; 0 returns the finite points unchanged.
    return_counts : bool
        Also return the number of input points in each voxel.

    Returns
    -------
    points : (M, 3) float
        The downsampled points.
    counts : (M,) int
        Only with ``return_counts``.

    References
    ----------
    Thesis section 3.1.3 (VoxelGrid, centroid per voxel).
    """
    if params.leaf_size == 0:
        pts = as_points(points)
        counts = np.ones(len(pts), dtype=np.int64)
    else:
        vg = filters.voxel_grid(points, params.leaf_size)
        pts, counts = vg.points, vg.counts
    return (pts, counts) if return_counts else pts


def remove_support(points: np.ndarray, up: np.ndarray, *, threshold: float, floor_height: float | None = None,
                   min_above: float = 0.2) -> np.ndarray:
    """Mask of the points to keep: drops the floor leaking into an item's segment (CNA step 1b).

    A segment's mask border picks up the floor (or tote bottom) around the item.  Under a thin
    item, or one standing on its edge, that ring is the largest horizontal plane of the segment,
    and CNA would grasp the floor.  The lowest layer (within ``1.5 threshold`` of the floor) is
    dropped when at least ``min_above`` of the points stand more than ``3 threshold`` above it and,
    unless the floor's height is known, the layer surrounds them (its horizontal extent contains
    theirs on both axes): a ring around an item, not the item's own lowest face.

    Parameters
    ----------
    points : (N, 3) float
        The downsampled segment.
    up : (3,) float
        Unit vector against gravity.
    threshold : float
        The shape threshold (m).
    floor_height : float, optional
        Known floor height along ``up`` (the tote's floor); default the 1st percentile of the
        points' heights.
    min_above : float
        Fraction of points that must stand above the layer.

    Returns
    -------
    (N,) bool
    """
    h = points @ up
    h0 = float(np.percentile(h, 1.0)) if floor_height is None else float(floor_height)
    layer = h <= h0 + 1.5 * threshold
    above = h > h0 + 3.0 * threshold
    keep = np.ones(len(points), dtype=bool)
    if layer.sum() < 3 or above.mean() < min_above:
        return keep
    if floor_height is not None:  # a known floor: the layer is the floor, wherever it shows
        return ~layer
    # horizontal axes from the cloud's own principal directions (frame-independent)
    flat = points - np.outer(h, up)
    c = flat[above].mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((flat[above] - c).T))
    axes = vecs[:, 1:].T  # the two largest: horizontal
    lay, top = (flat[layer] - c) @ axes.T, (flat[above] - c) @ axes.T
    surrounds = np.all(lay.min(axis=0) < top.min(axis=0)) and np.all(lay.max(axis=0) > top.max(axis=0))
    if surrounds:
        keep &= ~layer
    return keep


# ----------------------------------------------------------------------------------------------
# stage 2: plane or cylinder
# ----------------------------------------------------------------------------------------------
#: The "flat within noise" shortcut of ``shape="auto"`` takes only planes this close to level (deg):
#: a narrow strip along a tilted can side can look flat too.
_FAST_PATH_TILT_DEG = 15.0

#: Largest dense occupancy grid (cells) for the connectivity filter; beyond it a kNN graph is used.
_MAX_LABEL_CELLS = 8_000_000


def _largest_component(points: np.ndarray, idx: np.ndarray, tol: float) -> np.ndarray:
    """The largest connected piece of ``points[idx]``, pieces linked at about ``tol`` metres.

    The points are binned in cells of ``tol / 2`` and the occupied cells are labelled by
    26-connectivity (``scipy.ndimage.label``): points closer than ``tol / 2`` always link, points
    farther than ``sqrt(3) tol`` never do.  A kNN graph is used when the grid would be too big.
    """
    if tol <= 0 or len(idx) < 3:
        return idx
    sub = points[idx]
    cell = tol / 2
    ijk = np.floor((sub - sub.min(axis=0)) / cell).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    if float(np.prod(dims.astype(float))) <= _MAX_LABEL_CELLS:
        occ = np.zeros(tuple(int(d) for d in dims), dtype=bool)
        occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
        lab, _ = ndimage.label(occ, structure=np.ones((3, 3, 3), dtype=bool))
        labels = lab[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
    else:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        m = len(idx)
        dist, nb = cKDTree(sub).query(sub, k=min(8, m), distance_upper_bound=tol)
        ok = np.isfinite(dist)
        rows = np.broadcast_to(np.arange(m)[:, None], dist.shape)[ok]
        graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, nb[ok])), shape=(m, m))
        _, labels = connected_components(graph, directed=False)
    return idx[labels == np.bincount(labels).argmax()]


def _orient_plane(normal: np.ndarray, up: np.ndarray, plane_point: np.ndarray, segment_centroid: np.ndarray,
                  viewpoint: np.ndarray | None) -> np.ndarray:
    """Flip a plane normal outward: toward ``up`` for faces that see it, else to the viewpoint,
    else away from the segment's centroid."""
    s = float(normal @ up)
    if abs(s) >= 0.2:
        return normal if s > 0 else -normal
    if viewpoint is not None:
        side = float(normal @ (viewpoint - plane_point))
        if abs(side) > 1e-9:
            return normal if side > 0 else -normal
    side = float(normal @ (plane_point - segment_centroid))
    if abs(side) > 1e-6:
        return normal if side > 0 else -normal
    return normal if s >= 0 else -normal


def model_normals(fit: ShapeFit, points: np.ndarray) -> np.ndarray:
    """Outward unit normals of the extracted shape at ``points`` (M, 3).

    A plane gives its (oriented) normal everywhere; a cylinder the radial direction.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if fit.kind == "plane":
        return np.broadcast_to(fit.model.normal, pts.shape).copy()
    a = fit.model.axis
    rel = pts - fit.model.point_on_axis
    radial = rel - np.outer(rel @ a, a)
    n = np.linalg.norm(radial, axis=1, keepdims=True)
    fallback = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    return np.where(n > 1e-9, radial / np.maximum(n, 1e-300), fallback / np.linalg.norm(fallback))


def _rms(residuals: np.ndarray) -> float:
    return float(np.sqrt(np.mean(residuals**2))) if len(residuals) else float("inf")


def _subset(n: int, max_points: int) -> np.ndarray:
    """Evenly strided indices of at most ``max_points`` of ``n`` rows (voxel order is spatial)."""
    if n <= max_points:
        return np.arange(n)
    return np.linspace(0, n - 1, max_points).astype(np.intp)


def knn_normals(tree: cKDTree, points: np.ndarray, k: int, query: np.ndarray | None = None) -> np.ndarray:
    """Unoriented PCA normals over the ``k`` nearest neighbours, at ``points[query]`` (all by default).

    Uses the planner's shared KD-tree (the same PCA as :func:`graspkit.cloud.normals.estimate_normals`,
    without building a second tree).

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
    _, vecs = np.linalg.eigh(cov)
    return vecs[:, :, 0]


def _plane_residuals(n: np.ndarray, d: float, pts: np.ndarray) -> np.ndarray:
    return np.abs(pts @ n + d)


def _cylinder_residuals(model: Any, pts: np.ndarray, nrm: np.ndarray | None, w: float) -> np.ndarray:
    """PCL's cylinder residual: ``w * angle(normal, radial) + (1 - w) * |radial distance - r|``."""
    rel = pts - model.point_on_axis
    radial = rel - np.outer(rel @ model.axis, model.axis)
    rn = np.linalg.norm(radial, axis=1)
    dist = np.abs(rn - model.radius)
    if nrm is None or w == 0:
        return dist
    cos = np.abs(np.einsum("ij,ij->i", nrm, radial)) / np.maximum(rn, 1e-12)
    return w * np.arccos(np.clip(cos, 0.0, 1.0)) + (1 - w) * dist


def _fit_planes(points: np.ndarray, sample: np.ndarray, *, p: ShapeParams, up: np.ndarray, mode: str,
                max_tilt: float, rng: np.random.Generator, seg_centroid: np.ndarray,
                viewpoint: np.ndarray | None, max_planes: int | None = None) -> tuple[ShapeFit | None, str]:
    """Planes in turn: hypotheses drawn from ``points[sample]``, inliers counted over all points."""
    n_pts = len(points)
    free = np.ones(n_pts, dtype=bool)  # not yet taken by a previous plane
    sample = np.asarray(sample, dtype=np.intp)
    first: ShapeFit | None = None
    best: tuple[float, ShapeFit] | None = None
    reason = "no plane found"
    cos_tilt = np.cos(max_tilt)
    for attempt in range(max_planes or p.max_planes):  # a few planes in turn, largest first
        sub = sample[free[sample]]
        if len(sub) < max(p.min_inliers, 3):
            break
        sub = sub[_subset(len(sub), p.sac_max_points)]
        model, _, info = sac.fit(points[sub], "plane", method=p.sac_method, threshold=p.threshold,
                                 max_iterations=p.max_iterations, confidence=p.confidence, rng=rng,
                                 min_inliers=min(p.min_inliers, len(sub)))
        if model is None:
            reason = f"no plane found ({info.reason})"
            break
        pool = np.flatnonzero(free)
        mask = _plane_residuals(model.normal, model.d, points[pool]) <= p.threshold
        if mask.sum() >= 3:  # least-squares refit over all inliers, then the final inliers
            c = points[pool[mask]].mean(axis=0)
            _, vecs = np.linalg.eigh(np.cov((points[pool[mask]] - c).T))
            n0 = vecs[:, 0]
            mask = _plane_residuals(n0, -float(n0 @ c), points[pool]) <= p.threshold
        else:
            n0 = model.normal
        inl = _largest_component(points, pool[mask], p.cluster_tolerance)
        free[pool[mask]] = False
        if len(inl) < p.min_inliers:
            reason = f"the largest plane has {len(inl)} connected inliers (< min_inliers={p.min_inliers})"
            continue
        centre = points[inl].mean(axis=0)
        n = _orient_plane(n0, up, centre, seg_centroid, viewpoint)
        oriented = PlaneParams(n, -float(n @ centre))
        res = points[inl] @ n - float(n @ centre)
        tilt_deg = float(np.degrees(np.arccos(np.clip(n @ up, -1, 1))))
        fit = ShapeFit("plane", oriented, inl, len(inl), _rms(res),
                       {"plane": {"n_inliers": len(inl), "tilt_deg": tilt_deg, "rms": _rms(res),
                                  "sac_iterations": info.iterations, "attempt": attempt}})
        if first is None:
            first = fit
        if mode == "stow":
            # stow: several planes in turn, the one with most inliers x cos(tilt) wins, so a face
            # looking up beats a larger face seen edge-on, and a leaning book is still taken
            weight = len(inl) * max(float(n @ up), 0.0)
            if best is None or weight > best[0]:
                best = (weight, fit)
            continue
        if n @ up >= cos_tilt:
            return fit, ""
        reason = f"no plane faces up within max_tilt_deg={np.degrees(max_tilt):.0f}"
    if best is not None:
        return best[1], ""
    if first is not None and mode == "pick":
        first.support = 0
        return first, reason
    return None, reason


def _fit_cylinder(points: np.ndarray, sub: np.ndarray, nrm: np.ndarray, *, p: ShapeParams, up: np.ndarray,
                  mode: str, max_tilt: float, rng: np.random.Generator) -> tuple[ShapeFit | None, str]:
    """The cylinder: hypotheses on ``points[sub]`` with their normals ``nrm``, inliers over all points."""
    if len(sub) < max(p.min_inliers, 3):
        return None, "too few points for a cylinder"
    model, mask, info = sac.fit(points[sub], "cylinder", method=p.sac_method, threshold=p.threshold,
                                max_iterations=p.max_iterations, confidence=p.confidence, rng=rng,
                                normals=nrm, min_inliers=min(p.min_inliers, len(sub)),
                                radius_limits=p.cylinder_radius_range, normal_distance_weight=p.normal_weight,
                                refit=False)
    if model is None:
        return None, f"no cylinder found ({info.reason})"
    for _ in range(2):  # linear refit on the hypothesis's inliers, then on the refit's
        better = refit_cylinder(points[sub][mask], nrm[mask]) if mask.sum() >= 5 else None
        if better is None or not (p.cylinder_radius_range[0] <= better.radius <= p.cylinder_radius_range[1]):
            break
        model = better
        mask = _cylinder_residuals(model, points[sub], None, 0.0) <= p.threshold
    mask = _cylinder_residuals(model, points, None, 0.0) <= p.threshold
    inl = _largest_component(points, np.flatnonzero(mask), p.cluster_tolerance)
    if len(inl) < p.min_inliers:
        return None, f"the cylinder has {len(inl)} connected inliers (< min_inliers={p.min_inliers})"
    fit = ShapeFit("cylinder", model, inl, len(inl), 0.0)
    fit.rms = _rms(_cylinder_residuals(model, points[inl], None, 0.0))
    if mode == "pick":
        fit.support = int((model_normals(fit, points[inl]) @ up >= np.cos(max_tilt)).sum())
    fit.info = {"cylinder": {"n_inliers": len(inl), "support": fit.support, "radius": model.radius,
                             "rms": fit.rms, "sac_iterations": info.iterations}}
    return fit, ""


def refit_cylinder(points: np.ndarray, normals: np.ndarray) -> CylinderParams | None:
    """Linear least-squares cylinder through inliers with normals.

    The axis is the direction most perpendicular to the normals (the smallest eigenvector of
    ``sum n n^T``); the points projected on the plane perpendicular to it are fitted with a circle
    by the algebraic (Kasa) least squares.  Two small linear solves, instead of a non-linear fit.

    Parameters
    ----------
    points : (K, 3) float
    normals : (K, 3) float
        Unit normals (any sign).

    Returns
    -------
    CylinderParams or None
        None when the points are degenerate (all on a line, or no circle).
    """
    if len(points) < 5:
        return None
    _, vecs = np.linalg.eigh(normals.T @ normals)
    a = vecs[:, 0]
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    u, w = points @ e1, points @ e2
    A = np.column_stack([u, w, np.ones_like(u)])
    sol, _, rank, _ = np.linalg.lstsq(A, u * u + w * w, rcond=None)
    if rank < 3:
        return None
    cu, cw = sol[0] / 2, sol[1] / 2
    r2 = sol[2] + cu * cu + cw * cw
    if not np.isfinite(r2) or r2 <= 0:
        return None
    return CylinderParams(cu * e1 + cw * e2 + float((points @ a).mean()) * a, a, float(np.sqrt(r2)))


def _msac_cost(res: np.ndarray, t: float) -> float:
    """Mean truncated quadratic cost ``min(r^2, t^2) / t^2`` in [0, 1] (MSAC's)."""
    return float(np.mean(np.minimum(res * res, t * t)) / (t * t)) if len(res) else 1.0


def extract_shape(
    points: np.ndarray,
    *,
    params: ShapeParams = ShapeParams(),
    up: np.ndarray = np.array([0.0, 0.0, 1.0]),
    mode: str = "pick",
    max_tilt_deg: float = 45.0,
    rng: None | int | np.random.Generator = None,
    viewpoint: np.ndarray | None = None,
    tree: cKDTree | None = None,
) -> tuple[ShapeFit | None, str]:
    """Extract the most prominent plane or cylinder (CNA step 2).

    Parameters
    ----------
    points : (N, 3) float
        The downsampled segment (m).
    params : ShapeParams
        ``shape``, the PROSAC settings and the connectivity filter.
    up : (3,) float
        Unit vector against gravity.
    mode : {"pick", "stow"}
        In pick mode planes are extracted in turn until one faces ``up`` within
        ``max_tilt_deg``.
    max_tilt_deg : float
        Pick mode's tilt limit (degrees).
    rng : None, int or Generator
        Seeds PROSAC.
    viewpoint : (3,) float, optional
        Orients a plane nearly parallel to ``up``.
    tree : cKDTree, optional
        A tree over ``points`` to reuse (for the normals a cylinder needs).

    Returns
    -------
    fit : ShapeFit or None
    reason : str
        Why no (usable) shape was found ("" when one was).

    Notes
    -----
    The plane comes first, from all points: in pick mode the largest plane, in stow mode the best
    of up to ``max_planes`` (most inliers x cos(tilt)).  When it faces ``up`` within
    ``max_tilt_deg`` (and, for ``"auto"``, is within 15 degrees of level and flat within noise,
    see below) it is the answer and no normals are computed.  Otherwise PCA normals are computed,
    over the shared KD-tree, at an evenly strided subset of at most ``sac_max_points`` points:
    the points whose hypotheses are scored.  In pick mode the plane is then sought again, drawn
    only from the subset's points whose normal is within ``max_tilt_deg`` of ``up`` ("approach as
    vertical as possible"): the lid of a standing can is found even when its side has more points.
    The cylinder is hypothesised on the whole subset (its axis needs the whole visible side).
    Every model's inliers are taken over all points by distance alone, refitted (plane), and
    reduced to the largest connected piece.

    ``shape="auto"`` is decided as follows.  The plane is fitted first.  If it faces ``up``
    (pick mode) and its inliers' RMS residual is below ``planar_rms_fraction * threshold``, the
    surface is flat to within sensor noise and the plane is kept without trying a cylinder.
    Otherwise the cylinder is fitted too, and both are compared by their mean MSAC cost
    ``min(r^2, t^2) / t^2`` over the *usable* points (pick mode: those whose PCA normal is within
    ``max_tilt_deg`` of ``up``; stow mode: all).  The cylinder wins when its cost times
    ``(1 + auto_margin)`` is below the plane's.  A can lying down is a cylinder (a plane fits only
    a strip of it, with residuals spread over the whole threshold); a box face or a standing can's
    lid is a plane.

    References
    ----------
    Thesis section 3.1.3 ("extract a cylinder or a plane, depending on the most prominent object
    shape", PROSAC).
    """
    rng = as_rng(rng)
    up = check_up(up)
    pts = np.asarray(points, dtype=np.float64)
    seg_centroid = pts.mean(axis=0)
    tilt = np.deg2rad(max_tilt_deg)
    vp = None if viewpoint is None else np.asarray(viewpoint, dtype=np.float64)
    everything = np.arange(len(pts))
    if params.shape in ("plane", "auto"):
        # fast path: the largest plane (stow: the best of a few) from all points faces up and, for
        # "auto", is level and flat within noise: no normals needed
        first, first_reason = _fit_planes(pts, everything, p=params, up=up, mode=mode, max_tilt=tilt, rng=rng,
                                          seg_centroid=seg_centroid, viewpoint=vp,
                                          max_planes=1 if mode == "pick" else None)
        flat = first is not None and first.support and first.rms <= params.planar_rms_fraction * params.threshold \
            and first.model.normal @ up >= np.cos(np.deg2rad(_FAST_PATH_TILT_DEG))
        if first is not None and first.support and (params.shape == "plane" or flat):
            first.info["choice"] = "plane (largest plane faces up)" if params.shape == "plane" else \
                "plane (flat within noise)"
            return first, ""
        if mode == "stow" and params.shape == "plane":
            return first, first_reason
    tree = tree if tree is not None else cKDTree(pts)
    sub = _subset(len(pts), params.sac_max_points)
    nrm = knn_normals(tree, pts, params.normal_k, query=sub)
    if mode == "pick":
        usable = sub[np.abs(nrm @ up) >= np.cos(tilt)]
        if len(usable) < params.min_inliers:
            return None, (f"only {len(usable)} sampled points have a normal within max_tilt_deg={max_tilt_deg:g} "
                          f"of up (need {params.min_inliers})")
    else:
        usable = sub
    plane = None
    plane_reason = ""
    if params.shape in ("plane", "auto"):
        if mode == "stow" or (first is not None and first.support):
            plane, plane_reason = first, first_reason  # already the largest plane facing up
        else:
            plane, plane_reason = _fit_planes(pts, usable, p=params, up=up, mode=mode, max_tilt=tilt, rng=rng,
                                              seg_centroid=seg_centroid, viewpoint=vp)
        if params.shape == "plane":
            return plane, plane_reason
        if plane is not None and plane.support and plane.rms <= params.planar_rms_fraction * params.threshold:
            plane.info["choice"] = "plane (flat within noise)"
            return plane, ""
    cyl, cyl_reason = _fit_cylinder(pts, sub, nrm, p=params, up=up, mode=mode, max_tilt=tilt, rng=rng)
    if params.shape == "cylinder":
        return cyl, cyl_reason
    info = {**(plane.info if plane else {}), **(cyl.info if cyl else {})}
    if cyl is None or plane is None or not plane.support or not cyl.support:
        if plane is not None and plane.support:
            plane.info = {**info, "choice": "plane (no usable cylinder)"}
            return plane, ""
        if cyl is not None and cyl.support:
            cyl.info = {**info, "choice": "cylinder (no usable plane)"}
            return cyl, ""
        fit = plane if plane is not None else cyl
        if fit is not None:
            fit.info = {**info, "choice": fit.kind}
        return fit, "; ".join(r for r in (plane_reason, cyl_reason) if r) or "no shape found"
    u = pts[usable]
    cost_p = _msac_cost(_plane_residuals(plane.model.normal, plane.model.d, u), params.threshold)
    cost_c = _msac_cost(_cylinder_residuals(cyl.model, u, None, 0.0), params.threshold)
    info["auto_cost"] = {"plane": cost_p, "cylinder": cost_c, "n_usable": int(len(usable))}
    winner = cyl if cost_c * (1 + params.auto_margin) < cost_p else plane
    winner.info = {**info, "choice": winner.kind}
    return winner, ""


# ----------------------------------------------------------------------------------------------
# stages 3-4: centroid, Eq. 3.8, normals
# ----------------------------------------------------------------------------------------------
def shape_centroid(points: np.ndarray, fit: ShapeFit, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """Centroid of the extracted shape, placed on its surface (CNA step 3).

    For a plane it is the mean of the inliers (which lies on the plane).  For a cylinder the
    mean of the inliers lies inside the cylinder; it is pushed out radially onto the surface, to
    the middle of the visible side (for a can lying down seen from above: its crest).

    Parameters
    ----------
    points : (N, 3) float
        The downsampled cloud.
    fit : ShapeFit
    up : (3,) float
        Used when the inliers' mean is on the axis (the visible side is then unknown).

    Returns
    -------
    (3,) float
    """
    c = points[fit.inliers].mean(axis=0)
    if fit.kind == "plane":
        n = fit.model.normal
        return c - (c @ n + fit.model.d) * n
    a, p0, r = fit.model.axis, fit.model.point_on_axis, fit.model.radius
    foot = p0 + ((c - p0) @ a) * a
    radial = c - foot
    if np.linalg.norm(radial) < 1e-6:
        radial = up - (up @ a) * a
        if np.linalg.norm(radial) < 1e-6:
            radial = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    return foot + r * radial / np.linalg.norm(radial)


def near_centroid(points: np.ndarray, centroid: np.ndarray, max_distance: float) -> np.ndarray:
    """Boolean mask of the points within ``max_distance`` of ``centroid`` (Eq. 3.8).

    Parameters
    ----------
    points : (M, 3) float
    centroid : (3,) float
    max_distance : float
        Metres.

    Returns
    -------
    (M,) bool

    References
    ----------
    Thesis section 3.1.3, Eqs. 3.7-3.8 (L2 distance to the centroid, thresholded).
    """
    d = np.linalg.norm(np.asarray(points, dtype=np.float64) - centroid, axis=1)
    return d <= max_distance


def thin_candidates(points: np.ndarray, idx: np.ndarray, spacing: float) -> np.ndarray:
    """One point of ``points[idx]`` per cell of a ``spacing`` grid (the one nearest the cell's centre).

    Candidates closer than the robot's precision (about 1 cm) are redundant; thinning them bounds
    the patch fits.  ``spacing = 0`` keeps all.
    """
    if spacing <= 0 or len(idx) < 2:
        return idx
    sub = points[idx]
    rel = (sub - sub.min(axis=0)) / spacing
    ijk = np.floor(rel).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    d = np.einsum("ij,ij->i", rel - ijk - 0.5, rel - ijk - 0.5)
    order = np.lexsort((d, key))  # by cell, nearest the centre first
    ks = key[order]
    first = order[np.r_[True, ks[1:] != ks[:-1]]]
    return idx[np.sort(first)]


def patch_normals(tree: cKDTree, points: np.ndarray, centers: np.ndarray, radius: float, *, spacing: float,
                  reference_normals: np.ndarray, tangent_x: np.ndarray, margin: float = 0.0,
                  weights: np.ndarray | None = None, height: float | None = None,
                  centroid_only: bool = False) -> Any:
    """Surface normals at ``centers`` from the plane fit of their tool-sized patches (CNA step 4).

    A thin wrapper of :func:`graspkit.cna.quality.patch_statistics` choosing the neighbour
    capacity from the point ``spacing``; the same fit gives the gripper tests their planarity and
    coverage.
    """
    h = radius if height is None else height
    k = quality.neighbour_capacity(float(np.hypot(radius + margin, h)), spacing, len(points))
    return quality.patch_statistics(tree, points, centers, radius, k=k, reference_normals=reference_normals,
                                    tangent_x=np.broadcast_to(tangent_x, np.shape(centers)), margin=margin,
                                    weights=weights, height=h, centroid_only=centroid_only)


# ----------------------------------------------------------------------------------------------
# stage 5: poses with the comfortable roll
# ----------------------------------------------------------------------------------------------
def default_roll_reference(up: np.ndarray, roll: RollParams = RollParams()) -> np.ndarray:
    """Unit horizontal reference for tool x and for the Eq. 3.14 axes (3,).

    ``roll.roll_reference`` (or the cloud's x axis, or its y axis when x is parallel to ``up``)
    with its component along ``up`` removed.
    """
    up = np.asarray(up, dtype=np.float64)
    candidates = [np.asarray(roll.roll_reference)] if roll.roll_reference is not None else []
    candidates += [np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
    for r in candidates:
        h = r - (r @ up) * up
        if np.linalg.norm(h) > 0.2:
            return h / np.linalg.norm(h)
    raise InvalidParameterError(f"roll_reference {roll.roll_reference} is parallel to up {tuple(up)}")


def comfortable_frames(approaches: np.ndarray, up: np.ndarray, reference: np.ndarray,
                       roll_offset_deg: float = 0.0) -> np.ndarray:
    """Tool rotations with z = approach and the preassigned "comfortable" roll (CNA step 5).

    Tool x is ``reference`` projected onto the plane perpendicular to the approach.  Where the
    approach is within ~12 degrees of ``reference``, the reference turned 90 degrees about ``up``
    is used.  Then the frame is turned by ``roll_offset_deg`` about z (thesis Eqs. 3.11-3.13: a
    rotation about z composed with the normal's orientation).

    Parameters
    ----------
    approaches : (M, 3) float
        Tool z axes (into the surface).
    up : (3,) float
        Unit vector against gravity.
    reference : (3,) float
        Unit horizontal reference (see :func:`default_roll_reference`).
    roll_offset_deg : float
        Extra roll, degrees.

    Returns
    -------
    (M, 3, 3) float
        Columns: tool x, y, z in the cloud frame.

    References
    ----------
    Thesis section 3.1.3 (Eqs. 3.9-3.13) and 5.3 ("preassigned angular rolls around the z-axis").
    """
    z = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    alt = np.cross(up, reference)
    x = reference - (z @ reference)[:, None] * z
    x_alt = alt - (z @ alt)[:, None] * z
    nx = np.linalg.norm(x, axis=1, keepdims=True)
    na = np.linalg.norm(x_alt, axis=1, keepdims=True)
    x = np.where(nx > 0.2, x / np.maximum(nx, 1e-300), x_alt / np.maximum(na, 1e-300))
    y = np.cross(z, x)
    if roll_offset_deg:
        c, s = np.cos(np.deg2rad(roll_offset_deg)), np.sin(np.deg2rad(roll_offset_deg))
        x, y = c * x + s * y, -s * x + c * y
    return np.stack([x, y, z], axis=-1)


# ----------------------------------------------------------------------------------------------
# stage 6: scoring
# ----------------------------------------------------------------------------------------------
def score_grasps(positions: np.ndarray, approaches: np.ndarray, *, up: np.ndarray, x_axis: np.ndarray,
                 params: CNAParams, seal: np.ndarray, center_of_mass: np.ndarray,
                 patch_radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scores (higher is better) of the grasps, with the terms they are built from.

    ``thesis``: ``score = -S_i`` (Eq. 3.14, see :func:`graspkit.cna.quality.thesis_penalty`).
    ``quality``: ``score = -(S_i + w_com d_com + w_seal r (1 - q_seal))`` with ``d_com`` the
    centre-of-mass offset from the tool axis, ``q_seal`` the seal quality and ``r`` the patch
    radius (so a seal deficit is weighed in metres, like the position terms).

    Returns
    -------
    score, thesis_score, com : (M,) float each
        The score used, ``-S_i``, and ``d_com`` (m).

    References
    ----------
    Thesis section 3.1.3, Eq. 3.14.
    """
    s = params.ranking
    penalty = quality.thesis_penalty(positions, up, x_axis, w_x=s.w_x, w_y=s.w_y, w_z=s.w_z)
    com = quality.com_offset(positions, approaches, center_of_mass)
    if s.scoring == "thesis":
        return -penalty, -penalty, com
    total = penalty + s.w_com * com + s.w_seal * patch_radius * (1.0 - seal)
    return -total, -penalty, com


# ----------------------------------------------------------------------------------------------
# the chain
# ----------------------------------------------------------------------------------------------
def _spacing(tree: cKDTree, points: np.ndarray, leaf: float) -> float:
    if leaf > 0:
        return leaf
    step = max(1, len(points) // 256)
    d, _ = tree.query(points[::step], k=2)
    return float(np.median(d[:, 1])) if len(d) else 0.005


def _empty(reason: str, gripper: GripperSpec, params: CNAParams, points: np.ndarray, fit: ShapeFit | None,
           centroid: np.ndarray | None, timing: dict, n_in: int, cand: np.ndarray | None = None,
           cand_normals: np.ndarray | None = None, accepted: np.ndarray | None = None) -> CNAResult:
    info = {"mode": params.mode, "n_points": n_in, "n_downsampled": len(points), "timing_ms": timing,
            "shape": fit.kind if fit else None}
    g = Grasps.empty(reason, method=_METHOD, gripper=gripper.name, **info)
    c = cand if cand is not None else np.zeros(0, dtype=np.intp)
    return CNAResult(g, points, fit, centroid, c,
                     cand_normals if cand_normals is not None else np.zeros((0, 3)),
                     accepted if accepted is not None else np.zeros(len(c), bool), params, timing)


def run_cna(
    points: PointsLike,
    *,
    gripper: str | GripperSpec = VACUUM,
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    params: CNAParams | None = None,
    **kwargs: Any,
) -> CNAResult:
    """Run the whole CNA chain and keep the intermediates.

    Parameters are those of :func:`plan_cna`.

    Returns
    -------
    CNAResult
    """
    p = CNAParams.from_kwargs(params, **kwargs)
    spec = get_gripper(gripper)
    up = check_up(up)
    rng = as_rng(rng)
    timing: dict[str, float] = {}
    t0 = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t0
        t = time.perf_counter()
        timing[name] = (t - t0) * 1e3
        t0 = t

    raw = as_points(points, min_points=1)
    pts, counts = downsample(raw, p.downsample, return_counts=True)
    lap("downsample")
    if len(pts) < max(p.shape_fit.min_inliers, 3):
        return _empty(f"only {len(pts)} points after downsampling (need {p.shape_fit.min_inliers})",
                      spec, p, pts, None, None, timing, len(raw))

    # the floor, or the segment's lowest part: the Pincher's push-down stops above it
    support_level = float(np.percentile(pts @ up, 1.0))
    if p.shape_fit.remove_floor:
        floor = None if p.stow.tote is None else float(np.asarray(p.stow.tote.origin) @ up)
        keep = remove_support(pts, up, threshold=p.shape_fit.threshold, floor_height=floor)
        if not keep.all() and keep.sum() >= max(p.shape_fit.min_inliers, 3):
            pts, counts = pts[keep], counts[keep]
    viewpoint = None if p.pick.viewpoint is None else np.asarray(p.pick.viewpoint)
    tree = cKDTree(pts)
    fit, reason = extract_shape(pts, params=p.shape_fit, up=up, mode=p.mode, max_tilt_deg=p.pick.max_tilt_deg,
                                rng=rng, viewpoint=viewpoint, tree=tree)
    lap("shape")
    if fit is None:
        return _empty(reason, spec, p, pts, None, None, timing, len(raw))

    centroid = shape_centroid(pts, fit, up)
    spacing = _spacing(tree, pts, p.downsample.leaf_size)
    reference = default_roll_reference(up, p.roll)
    seg_centroid = pts.mean(axis=0)
    lap("centroid")

    geo = _tool_geometry(spec, p)

    inl = thin_candidates(pts, fit.inliers, p.centroid.candidate_spacing)
    central = near_centroid(pts[inl], centroid, p.centroid.max_centroid_distance)
    tiers = [inl[central]]
    if p.centroid.expand_search:
        tiers.append(inl[~central])

    tested, tested_normals, tested_ok, evs = [], [], [], []
    chosen = None
    reasons = []
    for tier, cand in enumerate(tiers):  # at most two tiers (central, then the rest)
        if len(cand) == 0:
            continue
        ev = _evaluate(pts, cand, tree=tree, spacing=spacing, fit=fit, up=up, reference=reference, p=p,
                       spec=spec, geo=geo, weights=counts)
        evs.append(ev)
        tested.append(cand)
        tested_normals.append(ev["normal"])
        tested_ok.append(ev["ok"])
        if ev["grasps"] is not None:
            chosen = (tier, ev["grasps"])
            break
        reasons.append(ev["reason"])
    relaxed = ""
    if chosen is None and p.centroid.relax_when_empty:
        # best effort: the candidates that only failed the gripper test, least violation first
        for ev in evs:
            if ev.get("relaxed") is not None:
                chosen = (2, ev["relaxed"])
                relaxed = reasons[0] if reasons else ev["reason"]
                break
    lap("normals")
    cand_all = np.concatenate(tested) if tested else np.zeros(0, np.intp)
    nrm_all = np.concatenate(tested_normals) if tested else np.zeros((0, 3))
    ok_all = np.concatenate(tested_ok) if tested else np.zeros(0, bool)
    if chosen is None:
        why = reasons[0] if reasons else "the extracted shape has no candidate point"
        return _empty(why, spec, p, pts, fit, centroid, timing, len(raw), cand_all, nrm_all, ok_all)

    tier, gr = chosen
    approach = gr["approach"]
    rot = comfortable_frames(approach, up, reference, p.roll.roll_offset_deg)
    contact = gr["position"]
    positions = contact
    if not spec.is_suction and p.pincher.pinch_depth:
        # push the fingertips into the material, never below the segment's lowest part
        descent = np.maximum(-(approach @ up), 1e-3)
        room = (contact @ up - support_level - _FLOOR_CLEARANCE) / descent
        depth = np.clip(room, 0.0, p.pincher.pinch_depth)
        positions = contact + depth[:, None] * approach
    score, thesis_score, com = score_grasps(positions, approach, up=up, x_axis=reference, params=p,
                                            seal=gr["seal"], center_of_mass=seg_centroid, patch_radius=geo["rim"])
    if tier == 2:  # relaxed grasps rank by their least violation of the gripper test first
        score = score - gr["violation"] * geo["rim"]
    order = np.argsort(-score, kind="stable")[: p.centroid.max_grasps]
    poses = pose_from_rt(rot[order], positions[order])
    if spec.is_suction:
        widths = np.full(len(order), np.nan)
    else:
        widths = np.full(len(order), p.pincher.width if p.pincher.width is not None else spec.max_opening)
    meta = {
        "contact": contact[order],
        "normal": gr["surface_normal"][order],
        "seal_quality": gr["seal"][order],
        "patch_rms": gr["rms"][order],
        "patch_step": gr["step"][order],
        "lip_coverage": gr["coverage"][order],
        "lip_spread": gr["spread"][order],
        "edge_clearance": gr["clearance"][order],
        "normal_deviation": gr["deviation"][order],
        "com_offset": com[order],
        "thesis_score": thesis_score[order],
        "wall": gr["wall"][order],
        "tier": np.full(len(order), tier, dtype=np.int64),
        "point_index": gr["point_index"][order],
    }
    lap("poses_scoring")
    info = {
        "mode": p.mode,
        "scoring": p.ranking.scoring,
        "shape": fit.kind,
        "shape_params": fit.model.as_array().tolist(),
        "shape_info": fit.info,
        "shape_inliers": int(len(fit.inliers)),
        "centroid": centroid.tolist(),
        "center_of_mass": seg_centroid.tolist(),
        "n_points": int(len(raw)),
        "n_downsampled": int(len(pts)),
        "n_candidates": int(len(cand_all)),
        "patch_radius": float(geo["rim"]),
        "timing_ms": timing,
    }
    if relaxed:
        info["relaxed"] = f"no candidate passed the gripper test, best effort returned: {relaxed}"
    grasps = Grasps.from_poses(poses, score[order], widths, method=_METHOD, gripper=spec.name, meta=meta, info=info)
    return CNAResult(grasps, pts, fit, centroid, cand_all, nrm_all, ok_all, p, timing)


#: Mean-shift steps of ``centre_on_patch`` (two take a contact to within ~1 mm of a 3 cm face's midline).
_MEAN_SHIFT_STEPS = 2

#: The Pincher's push-down never takes the fingertips closer than this to the segment's lowest part (m).
_FLOOR_CLEARANCE = 0.003


def _tool_geometry(spec: GripperSpec, p: CNAParams) -> dict[str, float]:
    """Radii of the tool patches: ``rim`` (support), ``seal`` (planarity contour), ``margin``,
    ``support_tol`` (slab of the support points) and ``tool_radius`` (wall clearance)."""
    if spec.is_suction:
        v = p.vacuum
        rim = v.patch_radius if v.patch_radius is not None else (spec.cup_radius or 0.0175)
        hole = spec.cup_inner_diameter / 2 if spec.cup_inner_diameter else 0.0
        seal = v.seal_radius if v.seal_radius is not None else (0.5 * (hole + rim) if hole else rim)
        return {"rim": rim, "seal": min(seal, rim), "margin": v.edge_margin, "support_tol": v.max_patch_step,
                "tool_radius": rim}
    q = p.pincher
    rim = q.footprint_radius if q.footprint_radius is not None else max(spec.outer_width / 2, 0.005)
    return {"rim": rim, "seal": min(rim, 0.0175), "margin": 0.0, "support_tol": q.support_tolerance,
            "tool_radius": max(spec.outer_width / 2, spec.finger_depth / 2)}


def _evaluate(pts: np.ndarray, cand: np.ndarray, *, tree: cKDTree, spacing: float, fit: ShapeFit, up: np.ndarray,
              reference: np.ndarray, p: CNAParams, spec: GripperSpec, geo: dict[str, float],
              weights: np.ndarray | None = None) -> dict:
    """Patch statistics, gripper and tilt tests, and the grasps (pick or stow) of one tier.

    Returns a dict with ``normal`` and ``ok`` per candidate, ``grasps`` (None when nothing
    passes) with the reason, and ``relaxed``: the grasps of the candidates that passed all but
    the gripper test (None when there are none).
    """
    centers = pts[cand]
    ref_n = model_normals(fit, centers)
    rim_r, seal_r = geo["rim"], geo["seal"]

    def support(c: np.ndarray, n: np.ndarray, centroid_only: bool = False) -> Any:
        # the surface under the rim: points near the tangent plane only (not a face beyond an edge)
        return patch_normals(tree, pts, c, rim_r, spacing=spacing, reference_normals=n, tangent_x=reference,
                             margin=0.0 if centroid_only else geo["margin"], weights=weights,
                             height=geo["support_tol"], centroid_only=centroid_only)

    for _ in range(_MEAN_SHIFT_STEPS if p.centroid.centre_on_patch else 0):
        # mean-shift steps: move each contact to the centroid of the surface under its rim, so
        # narrow faces are taken on their midline and contacts step back from edges
        shift = support(centers, ref_n, centroid_only=True) - centers
        shift -= np.einsum("mi,mi->m", shift, ref_n)[:, None] * ref_n
        centers = centers + np.where(np.isfinite(shift), shift, 0.0)
        ref_n = model_normals(fit, centers)
    sup = support(centers, ref_n)
    # vacuum: planarity on the lip's mid contour, in a tall slab so a knob rising under the lip
    # counts; Pincher: the surface's mean orientation under the fingertips
    st = patch_normals(tree, pts, centers, seal_r, spacing=spacing, reference_normals=ref_n, tangent_x=reference,
                       weights=weights, height=rim_r if spec.is_suction else geo["support_tol"])
    n = st.normal
    deviation = np.arccos(np.clip(np.einsum("mi,mi->m", n, ref_n), -1.0, 1.0))
    up_dot = n @ up
    out: dict[str, Any] = {"normal": n, "grasps": None, "relaxed": None}
    if spec.is_suction:
        v = p.vacuum
        max_dev = np.deg2rad(v.max_normal_deviation_deg)
        violation = (np.maximum(st.rms / v.max_patch_rms - 1, 0) + np.maximum(st.step / v.max_patch_step - 1, 0)
                     + np.maximum(deviation / max_dev - 1, 0) + np.maximum(v.min_lip_coverage - sup.coverage, 0)
                     + np.maximum(v.min_lip_spread - sup.spread, 0))
        grip_ok = (violation == 0) & (st.count >= 5)
        grip_reason = (f"no point of the {fit.kind} passes the vacuum seal test (patch rms <= {v.max_patch_rms} m, "
                       f"step <= {v.max_patch_step} m, lip coverage >= {v.min_lip_coverage}, lip spread >= "
                       f"{v.min_lip_spread}, normal deviation <= {v.max_normal_deviation_deg} deg)")
    else:
        violation = np.maximum(p.pincher.min_footprint_coverage - sup.coverage, 0)
        grip_ok = (violation == 0) & (sup.count >= 3)
        grip_reason = (f"no point of the {fit.kind} has material under the whole Pincher footprint "
                       f"(coverage >= {p.pincher.min_footprint_coverage})")
    violation = np.where(np.isfinite(violation), violation, 1e3)
    if p.mode == "pick":
        tilt_ok = up_dot >= np.cos(np.deg2rad(p.pick.max_tilt_deg))
        tilt_reason = f"no surface normal within max_tilt_deg={p.pick.max_tilt_deg} of up"
    else:
        tilt_ok = up_dot > 0.05
        tilt_reason = "every surface normal faces sideways or down"
    ok = grip_ok & tilt_ok
    out["ok"] = ok

    def build(idx: np.ndarray) -> tuple[dict | None, str]:
        if len(idx) == 0:
            return None, ""
        if p.mode == "stow":
            rows, approach, app_dev, wall = _stow_approaches(n[idx], up, reference, p)
        else:
            rows = np.arange(len(idx))
            approach, app_dev = -n[idx], np.zeros(len(idx))
            wall = np.zeros(len(idx), dtype=np.int64)
        sel = idx[rows]
        if p.stow.tote is not None and len(sel):
            margin_w = p.stow.wall_margin if p.stow.wall_margin is not None else geo["tool_radius"]
            clear = stow.wall_clearance(st.centroid[sel], approach, up, p.stow.tote, p.stow.clearance_length)
            keep = clear >= margin_w
            sel, approach, app_dev, wall = sel[keep], approach[keep], app_dev[keep], wall[keep]
        if len(sel) == 0:
            return None, ("every grasp is too close to a tote wall for the tool's path (or no stow basis "
                          "option fits the surface)")
        nn = n[sel]
        # the contact: the centroid of the surface under the rim, put on the fitted patch plane
        c_sup = sup.centroid[sel]
        position = c_sup - np.einsum("mi,mi->m", c_sup - st.centroid[sel], nn)[:, None] * nn
        dev_total = np.maximum(deviation[sel], app_dev)
        if spec.is_suction:
            seal = quality.seal_quality(sup.coverage[sel], st.rms[sel], dev_total, max_rms=p.vacuum.max_patch_rms,
                                        max_deviation=np.deg2rad(p.vacuum.max_normal_deviation_deg),
                                        margin_coverage=quality.margin_factor(sup.clearance[sel], seal_r,
                                                                              geo["margin"]),
                                        spread=sup.spread[sel])
        else:
            seal = np.clip(sup.coverage[sel], 0.0, 1.0) * np.clip(1.0 - app_dev / (np.pi / 2), 0.0, 1.0)
        return {"approach": approach, "position": position, "surface_normal": nn, "seal": seal,
                "rms": st.rms[sel], "step": st.step[sel], "coverage": sup.coverage[sel], "spread": sup.spread[sel],
                "clearance": sup.clearance[sel],
                "deviation": dev_total, "wall": wall, "point_index": cand[sel], "violation": violation[sel]}, ""

    grasps, why = build(np.flatnonzero(ok))
    if grasps is not None:
        out["grasps"] = grasps
        out["reason"] = ""
        return out
    if not tilt_ok.any():
        out["reason"] = tilt_reason
        return out
    out["reason"] = why or grip_reason
    if p.centroid.relax_when_empty:
        relaxed, _ = build(np.flatnonzero(tilt_ok & (st.count >= 3) & np.isfinite(st.rms)))
        out["relaxed"] = relaxed
    return out


def _stow_approaches(normals: np.ndarray, up: np.ndarray, reference: np.ndarray,
                     p: CNAParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Stow mode: classify and build the basis-frame approaches (see :mod:`graspkit.cna.stow`)."""
    if p.stow.tote is not None:
        east, north = p.stow.tote.axes(up)
    else:
        east, north = reference, np.cross(up, reference)
    codes = stow.classify_walls(normals, up, east, north, p.stow.tilt_threshold_c)
    if p.stow.snap_to_basis:
        rows, approach, dev = stow.basis_options(codes, normals, up, east, north, p.stow)
    else:
        rows = np.arange(len(normals))
        approach, dev = -normals, np.zeros(len(normals))
    return rows, approach, dev, codes[rows]


def plan_cna(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = VACUUM,
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    params: CNAParams | None = None,
    **kwargs: Any,
) -> Grasps:
    """Plan suction or pinch grasps with the Centroid Normals Approach.

    Parameters
    ----------
    cloud : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        One item's segment, metres.  NaN rows are ignored.
    gripper : str or GripperSpec
        ``"vacuum"`` (seal tests on the cup patch) or ``"pincher"`` (a pinch at the centre for
        deformable items, width = the maximum opening).
    up : (3,) float
        Direction against gravity in the cloud's frame.
    rng : None, int or numpy Generator
        Seeds PROSAC; the same seed gives the same grasps.
    params : CNAParams, optional
        All parameters at once; ``**kwargs`` override fields by name.
    **kwargs
        Any :class:`CNAParams` field or stage field by name: ``mode="pick" | "stow"``,
        ``shape="auto" | "plane" | "cylinder"``, ``scoring="quality" | "thesis"``,
        ``leaf_size``, ``max_tilt_deg``, ``max_centroid_distance``, ``roll_reference``,
        ``tote=ToteGeometry(...)``, ...

    Returns
    -------
    Grasps
        Best first (higher score is better: ``score = -S`` of Eq. 3.14, plus the quality terms
        with ``scoring="quality"``).  ``meta`` holds per grasp ``normal``, ``seal_quality``,
        ``patch_rms``, ``lip_coverage``, ``normal_deviation`` (rad), ``com_offset`` (m),
        ``thesis_score`` (``-S``), ``wall`` (index into ``WALL_NAMES``), ``tier`` (0 = within
        the Eq. 3.8 distance) and ``point_index``.  Empty with ``info["reason"]`` when no grasp
        passes.

    Raises
    ------
    InvalidParameterError
        An unknown parameter name or a value out of range.
    InvalidCloudError, EmptyCloudError
        Points that are not an ``(N, 3)`` array, or none finite.

    References
    ----------
    Thesis section 3.1.3 (Figures 3.7-3.9, Eqs. 3.7-3.14), sections 5.2-5.3.
    """
    return run_cna(cloud, gripper=gripper, up=up, rng=rng, params=params, **kwargs).grasps
