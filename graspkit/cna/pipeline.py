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

The stages live in :mod:`graspkit.cna.shape` (1-2), :mod:`graspkit.cna.candidates` (3-6) and
:mod:`graspkit.cna.gripper_checks` (the tool tests); this module wires them and re-exports them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..cloud.normals import knn_normals
from ..cloud.types import PointsLike, as_points
from ..grasp import Grasps
from ..grippers import GripperSpec, VACUUM, get_gripper
from .._validate import as_rng, check_up, support_reason
from ..transforms import pose_from_rt
from .candidates import (comfortable_frames, default_roll_reference, near_centroid, patch_normals, score_grasps,
                         shape_centroid, thin_candidates)
from .gripper_checks import evaluate_tier, tool_geometry
from .params import CNAParams
from ..robust.options import POOL_SIZE, finish_pool, robust_options
from ..robust.params import support_level as robust_support
from .soft import soft_depths
from .shape import ShapeFit, downsample, extract_shape, model_normals, refit_cylinder, remove_support

#: Smallest extent (m) of a cloud CNA plans on (the minimum-support rule of :func:`plan_cna`).
MIN_EXTENT = 0.001

__all__ = [
    "MIN_EXTENT",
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
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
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
    opts = robust_options(obstacles, imprecision, rank, mass, soft)
    soft_on = not spec.is_suction and (True if opts.soft is None else bool(opts.soft))
    timing: dict[str, float] = {}
    t0 = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t0
        t = time.perf_counter()
        timing[name] = (t - t0) * 1e3
        t0 = t

    raw = as_points(points, min_points=1)
    # minimum support: shape_fit.min_inliers distinct points (0.1 mm grid) and 1 mm across
    few = support_reason(raw, min_points=p.shape_fit.min_inliers, min_extent=MIN_EXTENT, planner="CNA")
    if few is not None:
        return _empty(few, spec, p, raw[:0], None, None, timing, len(raw))
    pts, counts = downsample(raw, p.downsample, return_counts=True)
    lap("downsample")
    if len(pts) < max(p.shape_fit.min_inliers, 3):
        return _empty(f"only {len(pts)} points after downsampling (need {p.shape_fit.min_inliers})",
                      spec, p, pts, None, None, timing, len(raw))

    # the floor, or the segment's lowest part: the Pincher's push-down stops above it
    support_level = robust_support(pts, up, None, opts.obstacles)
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

    geo = tool_geometry(spec, p)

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
        ev = evaluate_tier(pts, cand, tree=tree, spacing=spacing, fit=fit, up=up, reference=reference, p=p,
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
    contact = gr["position"]
    positions = contact
    tiers = np.full(len(contact), tier, dtype=np.int64)
    floor_h = support_level if p.stow.tote is None else float(np.asarray(p.stow.tote.origin) @ up)
    if soft_on:
        # the robust pinch map: each candidate at its cell's depth, and the thickest spots join the pool
        positions, spots, tops = soft_depths(pts, contact, approach, spec, up=up, floor_height=floor_h,
                                             imprecision=opts.imprecision, max_depth=p.pincher.soft_max_depth, rng=rng)
        gr = _with_spots(gr, tops, up)
        approach = np.concatenate([approach, np.repeat(-up[None], len(spots), axis=0)])
        contact = np.concatenate([contact, tops])
        positions = np.concatenate([positions, spots])
        tiers = np.concatenate([tiers, np.full(len(spots), _SPOT_TIER, dtype=np.int64)])
    elif not spec.is_suction and p.pincher.pinch_depth:
        # push the fingertips into the material, never below the segment's lowest part
        descent = np.maximum(-(approach @ up), 1e-3)
        room = (contact @ up - support_level - _FLOOR_CLEARANCE) / descent
        depth = np.clip(room, 0.0, p.pincher.pinch_depth)
        positions = contact + depth[:, None] * approach
    rot = comfortable_frames(approach, up, reference, p.roll.roll_offset_deg)
    score, thesis_score, com = score_grasps(positions, approach, up=up, x_axis=reference, params=p,
                                            seal=gr["seal"], center_of_mass=seg_centroid, patch_radius=geo["rim"])
    if tier == 2:  # relaxed grasps rank by their least violation of the gripper test first
        score = score - np.nan_to_num(gr["violation"]) * geo["rim"]
    order = np.argsort(-score, kind="stable")[:POOL_SIZE]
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
        "tier": tiers[order],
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
    info["soft"] = bool(soft_on)
    pool = Grasps.from_poses(poses, score[order], widths, method=_METHOD, gripper=spec.name, meta=meta, info=info)
    grasps = finish_pool(pool, pts, spec, opts, up=up, rng=rng, max_grasps=p.centroid.max_grasps, soft=soft_on,
                         floor_height=floor_h, segment=raw)
    lap("robust")
    return CNAResult(grasps, pts, fit, centroid, cand_all, nrm_all, ok_all, p, timing)


#: ``meta["tier"]`` of a pinch spot that the soft-item map added to the pool.
_SPOT_TIER = 3


def _with_spots(gr: dict, tops: np.ndarray, up: np.ndarray) -> dict:
    """CNA's per-candidate arrays extended by the pinch-map spots (no patch test: NaN, or -1 for indices)."""
    n = len(tops)
    out = dict(gr)
    for key, v in gr.items():
        if not isinstance(v, np.ndarray) or v.ndim == 0:
            continue
        fill = -1 if np.issubdtype(v.dtype, np.integer) else (False if v.dtype == bool else np.nan)
        out[key] = np.concatenate([v, np.full((n,) + v.shape[1:], fill, dtype=v.dtype)])
    out["surface_normal"] = np.concatenate([gr["surface_normal"], np.repeat(up[None], n, axis=0)])
    out["seal"] = np.concatenate([gr["seal"], np.ones(n)])
    out["wall"] = np.concatenate([gr["wall"], np.zeros(n, dtype=gr["wall"].dtype)])  # planar: a top-down pinch
    return out


#: The Pincher's push-down never takes the fingertips closer than this to the segment's lowest part (m).
_FLOOR_CLEARANCE = 0.003


def plan_cna(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = VACUUM,
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    params: CNAParams | None = None,
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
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
        passes, and for a cloud below the minimum support: fewer than ``min_inliers`` (default
        12) distinct points on a 0.1 mm grid (repeated rows count once), or less than
        :data:`MIN_EXTENT` = 1 mm across.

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
    return run_cna(cloud, gripper=gripper, up=up, rng=rng, params=params, obstacles=obstacles, imprecision=imprecision,
                   rank=rank, mass=mass, soft=soft, **kwargs).grasps
