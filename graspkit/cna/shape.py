"""CNA stages 1-2: the voxel grid, the support removal and the plane or cylinder (thesis Figure 3.7).

:func:`downsample` replaces each voxel by the centroid of its points; :func:`remove_support` drops
the floor that leaks into a segment; :func:`extract_shape` finds the most prominent plane or
cylinder by sample consensus (:mod:`graspkit.cloud.sac`), its inliers kept connected
(:func:`graspkit.cloud.segment.largest_component`).  The plane loop here is CNA's own (it
orients each plane and, in stow mode, weighs planes by how much they face up), not the generic
:func:`graspkit.cloud.sac.extract_models`.

References
----------
Thesis section 3.1.3 (Figure 3.7), sections 5.2-5.3.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..cloud import filters, sac
from ..cloud.models import (PlaneParams, cylinder_residuals, even_subset, plane_residuals,
                            refit_cylinder_linear)
from ..cloud.normals import knn_normals
from ..cloud.sac import msac_cost
from ..cloud.segment import largest_component
from ..cloud.types import PointsLike, as_points
from .._validate import as_rng, check_up
from ..transforms import orthonormal_axis
from .params import DownsampleParams, ShapeParams

__all__ = ["ShapeFit", "downsample", "remove_support", "extract_shape", "model_normals", "refit_cylinder"]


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
    return np.where(n > 1e-9, radial / np.maximum(n, 1e-300), orthonormal_axis(a))


def _rms(residuals: np.ndarray) -> float:
    return float(np.sqrt(np.mean(residuals**2))) if len(residuals) else float("inf")


#: Old name of :func:`graspkit.cloud.models.refit_cylinder_linear`, kept for existing imports.
refit_cylinder = refit_cylinder_linear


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
        sub = sub[even_subset(len(sub), p.sac_max_points)]
        model, _, info = sac.fit(points[sub], "plane", method=p.sac_method, threshold=p.threshold,
                                 max_iterations=p.max_iterations, confidence=p.confidence, rng=rng,
                                 min_inliers=min(p.min_inliers, len(sub)))
        if model is None:
            reason = f"no plane found ({info.reason})"
            break
        pool = np.flatnonzero(free)
        mask = plane_residuals(model.normal, model.d, points[pool]) <= p.threshold
        if mask.sum() >= 3:  # least-squares refit over all inliers, then the final inliers
            c = points[pool[mask]].mean(axis=0)
            _, vecs = np.linalg.eigh(np.cov((points[pool[mask]] - c).T))
            n0 = vecs[:, 0]
            mask = plane_residuals(n0, -float(n0 @ c), points[pool]) <= p.threshold
        else:
            n0 = model.normal
        inl = largest_component(points, pool[mask], p.cluster_tolerance)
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
        better = refit_cylinder_linear(points[sub][mask], nrm[mask]) if mask.sum() >= 5 else None
        if better is None or not (p.cylinder_radius_range[0] <= better.radius <= p.cylinder_radius_range[1]):
            break
        model = better
        mask = cylinder_residuals(model, points[sub], None, 0.0) <= p.threshold
    mask = cylinder_residuals(model, points, None, 0.0) <= p.threshold
    inl = largest_component(points, np.flatnonzero(mask), p.cluster_tolerance)
    if len(inl) < p.min_inliers:
        return None, f"the cylinder has {len(inl)} connected inliers (< min_inliers={p.min_inliers})"
    fit = ShapeFit("cylinder", model, inl, len(inl), 0.0)
    fit.rms = _rms(cylinder_residuals(model, points[inl], None, 0.0))
    if mode == "pick":
        fit.support = int((model_normals(fit, points[inl]) @ up >= np.cos(max_tilt)).sum())
    fit.info = {"cylinder": {"n_inliers": len(inl), "support": fit.support, "radius": model.radius,
                             "rms": fit.rms, "sac_iterations": info.iterations}}
    return fit, ""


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
    sub = even_subset(len(pts), params.sac_max_points)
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
    cost_p = msac_cost(plane_residuals(plane.model.normal, plane.model.d, u), params.threshold)
    cost_c = msac_cost(cylinder_residuals(cyl.model, u, None, 0.0), params.threshold)
    info["auto_cost"] = {"plane": cost_p, "cylinder": cost_c, "n_usable": int(len(usable))}
    winner = cyl if cost_c * (1 + params.auto_margin) < cost_p else plane
    winner.info = {**info, "choice": winner.kind}
    return winner, ""
