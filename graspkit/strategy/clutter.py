"""Clutter mode: ranked grasps over every item of a whole tote cloud, without segmentation.

The thesis's planners get one item's segment from the vision pipeline (section 4.1.3).  Its
future work (section 6.2) asks for picking from dense clutter instead: a list of grasps over all
items of a tote, and emptying the tote.  :func:`plan_clutter` does that:

1. **Background.**  The tote's floor and walls are removed, either from the known tote geometry
   (``background="tote"``, the ARC'17 tote centred at the cloud origin by default) or as the
   dominant horizontal / vertical planes of the cloud (``background="planes"``).
2. **Surfaces.**  The rest is voxelised, split into Euclidean clusters (a KD-tree pair query and
   connected components), and each cluster into surfaces by iterative plane extraction (PROSAC,
   :func:`graspkit.cloud.sac.extract_models`), then cylinders on what is left.  Every plane or
   cylinder inlier set is split again into connected pieces, so one plane never spans two items.
3. **Planning.**  CNA runs on each surface (plane surfaces with ``shape="plane"``, cylinders with
   ``shape="cylinder"``, the rest with ``shape="auto"``) for each requested gripper; HAF and AGILE
   run once on the whole background-free cloud (they were designed for scenes).
4. **Ranking.**  The grasps of every source are merged and re-ranked by a clutter score: the
   planner's own score, normalised to [0, 1] within its source (planner + gripper), plus the
   height of the grasp in the pile (top items are free; lower ones are covered), plus a prior
   per source (CNA + vacuum first, as the thesis's Table 4.7 does).

Every grasp carries ``meta``: ``source`` (``"cna+vacuum"``...), ``planner``, ``gripper``,
``surface`` (index, -1 for whole-cloud planners), ``surface_kind``, ``surface_points``,
``surface_center`` (3,) and ``surface_radius`` (m; the grasp position and 0 for whole-cloud
planners), ``height`` (m above the floor) and ``planner_score``.  ``Grasps.gripper`` is the gripper of the
best grasp, or ``"mixed"`` when several grippers were asked for; read each grasp's
``meta["gripper"]``.

>>> import graspkit
>>> grasps = graspkit.plan_grasps(tote_cloud, method="clutter", grippers=("vacuum", "pincher"))  # doctest: +SKIP

References
----------
Thesis section 6.2 (future work: clutter), section 3.1.3 (CNA), sections 3.1.1-3.1.2 (HAF and
AGILE need no segmentation), Table 4.7 (CNA first).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..cloud.segment import euclidean_clusters
from ..cloud.types import Cloud, PointsLike, as_cloud, as_points
from ..errors import GraspkitError, InvalidParameterError, ModelFileError, UnknownMethodError
from ..grasp import Grasps
from ..grippers import GripperSpec, get_gripper
from ..haf.params import grid_for_area
from .._validate import as_rng, check_up, support_reason
from .clutter_clearance import clearance_mask
from .clutter_params import CLUTTER_PLANNERS, ClutterParams
from .clutter_segment import Surface, extract_surfaces, heights, remove_background

__all__ = ["ClutterParams", "Surface", "ClutterResult", "remove_background", "euclidean_clusters",
           "extract_surfaces", "clearance_mask", "plan_clutter", "run_clutter", "CLUTTER_PLANNERS"]

log = logging.getLogger(__name__)

#: Fewest distinct points (0.1 mm grid) and smallest extent (m) of a scene clutter mode plans on.
MIN_POINTS, MIN_EXTENT = 10, 0.001


@dataclass
class ClutterResult:
    """:func:`run_clutter` with its intermediate results.

    Attributes
    ----------
    grasps : Grasps
        The merged, re-ranked grasps (best first).
    surfaces : list of Surface
        The surfaces CNA planned on, highest first.
    foreground : (N,) bool
        Input rows kept after background removal.
    timings : dict of str to float
        Seconds per stage (``background``, ``surfaces``, ``cna``, ``haf``, ``agile``, ``total``).
    skipped : dict of str to str
        Planners that could not run and why (e.g. AGILE without its trained model).
    """

    grasps: Grasps
    surfaces: list[Surface]
    foreground: np.ndarray
    timings: dict[str, float]
    skipped: dict[str, str]


def _grippers(params: ClutterParams, gripper: GripperSpec) -> list[GripperSpec]:
    return [gripper] if params.grippers is None else [get_gripper(g) for g in params.grippers]


def _tag(grasps: Grasps, *, planner: str, gripper: str, surface: int, kind: str, n_points: int,
         up: np.ndarray, params: ClutterParams, extent: tuple[np.ndarray, float] | None = None,
         deferred: bool | np.ndarray = False) -> Grasps:
    m = len(grasps)
    centre = np.tile(extent[0], (m, 1)) if extent is not None else grasps.positions.copy()
    radius = np.full(m, extent[1] if extent is not None else 0.0)
    return Grasps(grasps.poses, grasps.scores, grasps.widths, method=planner, gripper=gripper, meta={
        "source": np.full(m, f"{planner}+{gripper}", dtype=object),
        "planner": np.full(m, planner, dtype=object),
        "gripper": np.full(m, gripper, dtype=object),
        "surface": np.full(m, surface, dtype=np.int64),
        "surface_kind": np.full(m, kind, dtype=object),
        "surface_points": np.full(m, n_points, dtype=np.int64),
        "height": heights(grasps.positions, up, params) if m else np.zeros(0),
        "planner_score": grasps.scores.copy(),
        "surface_center": centre,
        "surface_radius": radius,
        "deferred": np.broadcast_to(np.asarray(deferred, dtype=bool), (m,)).copy(),
    })


def _rank(grasps: Grasps, params: ClutterParams) -> Grasps:
    """Clutter score: normalised planner score per source + relative height + source prior."""
    if not len(grasps):
        return grasps
    src = np.asarray(grasps.meta["source"]).astype(str)
    s = np.asarray(grasps.meta["planner_score"], dtype=np.float64)
    names, inv = np.unique(src, return_inverse=True)
    lo = np.full(len(names), np.inf)
    hi = np.full(len(names), -np.inf)
    np.minimum.at(lo, inv, s)
    np.maximum.at(hi, inv, s)
    span = hi - lo
    norm = np.where(span[inv] > 1e-12, (s - lo[inv]) / np.where(span[inv] > 1e-12, span[inv], 1.0), 1.0)
    h = np.asarray(grasps.meta["height"], dtype=np.float64)
    hrel = (h - h.min()) / max(float(np.ptp(h)), 1e-3)
    prior_map = dict(params.source_prior)
    prior = np.array([prior_map.get(n, 0.0) for n in names])[inv]
    score = params.weight_score * norm + params.weight_height * hrel + prior
    if "deferred" in grasps.meta:  # surfaces where something failed go last
        score = score - params.defer_penalty * np.asarray(grasps.meta["deferred"], dtype=bool)
    if "clear" in grasps.meta:  # grasps whose path looks blocked come after every free one
        score = score - 2 * params.defer_penalty * ~np.asarray(grasps.meta["clear"], dtype=bool)
    out = Grasps(grasps.poses, score, grasps.widths, method=grasps.method, gripper=grasps.gripper,
                 meta=grasps.meta, info=grasps.info)
    return out.sorted()


def run_clutter(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = "vacuum",
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    params: ClutterParams | None = None,
    **kwargs: Any,
) -> ClutterResult:
    """Clutter mode with its surfaces, timings and skipped planners (see :func:`plan_clutter`)."""
    from ..planners import plan_grasps

    t_start = time.perf_counter()
    params = params or ClutterParams()
    if kwargs:
        params = replace(params, **{k: v for k, v in kwargs.items() if k in {f.name for f in fields(ClutterParams)}})
        bad = sorted(set(kwargs) - {f.name for f in fields(ClutterParams)})
        if bad:
            raise InvalidParameterError(f"unknown clutter parameter(s) {bad}; valid: "
                                        f"{sorted(f.name for f in fields(ClutterParams))}")
    upv = check_up(up)
    gen = as_rng(rng)
    spec = get_gripper(gripper)
    c = as_cloud(cloud)
    timings: dict[str, float] = {}
    skipped: dict[str, str] = {}
    # minimum support: MIN_POINTS distinct points (0.1 mm grid), MIN_EXTENT across; none finite raises
    few = support_reason(as_points(c, warn_units=False), min_points=MIN_POINTS, min_extent=MIN_EXTENT,
                         planner="clutter mode")
    if few is not None:
        names = sorted({g.name for g in _grippers(params, spec)})
        g = Grasps.empty(few, method="clutter", gripper=names[0] if len(names) == 1 else "mixed", n_points=len(c))
        return ClutterResult(grasps=g, surfaces=[], foreground=np.zeros(len(c), bool), timings=timings,
                             skipped=skipped)
    t0 = time.perf_counter()
    fg = remove_background(c, up=upv, params=params, rng=gen)
    timings["background"] = time.perf_counter() - t0
    parts: list[Grasps] = []
    surfaces: list[Surface] = []
    specs = _grippers(params, spec)
    if "cna" in params.planners:
        t0 = time.perf_counter()
        surfaces = extract_surfaces(c, up=upv, params=params, rng=gen, foreground=fg)
        timings["surfaces"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        avoid_pos = np.array([a[0] for a in params.avoid]).reshape(-1, 3)
        avoid_grip = np.array([a[1] for a in params.avoid], dtype=object)
        for k, surf in enumerate(surfaces):  # one loop per extracted surface
            seg = Cloud(c.points[surf.indices])
            centre = seg.points.mean(axis=0)
            extent = (centre, float(np.percentile(np.linalg.norm(seg.points - centre, axis=1), 95)))
            shape = {"plane": "plane", "cylinder": "cylinder"}.get(surf.kind, "auto")
            banned: set[str] = set()
            if len(avoid_pos):
                near = np.isfinite(cKDTree(seg.points).query(avoid_pos, distance_upper_bound=params.avoid_radius)[0])
                banned = {str(x) for x in avoid_grip[near]}
                deferred = bool(near.any())
            else:
                deferred = False
            for g in specs:
                if g.name in banned:
                    continue
                try:
                    cna_kw = {"shape": shape, **dict(params.cna_params)}
                    got = plan_grasps(seg, method="cna", gripper=g, rng=gen, up=upv, **cna_kw)
                except GraspkitError as exc:
                    log.debug("CNA on surface %d failed: %s", k, exc)
                    continue
                if len(got) and not g.is_suction and params.pinch_depth > 0:
                    poses = got.poses.copy()
                    poses[:, :3, 3] += params.pinch_depth * poses[:, :3, 2]
                    got = Grasps(poses, got.scores, got.widths, method=got.method, gripper=got.gripper,
                                 meta=got.meta, info=got.info)
                if len(got):
                    parts.append(_tag(got.top(params.grasps_per_surface), planner="cna", gripper=g.name,
                                      surface=k, kind=surf.kind, n_points=len(surf.indices), up=upv,
                                      params=params, extent=extent, deferred=deferred))
        timings["cna"] = time.perf_counter() - t0
    fg_cloud = Cloud(c.points[fg]) if np.count_nonzero(fg) else None
    for name in ("haf", "agile"):
        if name not in params.planners:
            continue
        t0 = time.perf_counter()
        extra = dict(params.haf_params if name == "haf" else params.agile_params)
        if name == "haf":
            sx, sy, _ = params.tote_size
            extra = {**grid_for_area(params.tote_origin, (sx, sy)), **extra}
        else:  # in a tote the hand comes from above: side approaches would sweep through the walls
            extra = {"max_approach_angle_deg": 45.0, **extra}
        for g in specs:
            if g.kind != "parallel":
                continue
            if fg_cloud is None or len(fg_cloud) < 10:
                skipped[name] = "no foreground points"
                continue
            try:
                got = plan_grasps(fg_cloud, method=name, gripper=g, rng=gen, up=upv, **extra)
            except (ModelFileError, UnknownMethodError) as exc:
                skipped[name] = str(exc)
                log.info("clutter mode: %s skipped (%s)", name, exc)
                break
            except GraspkitError as exc:
                skipped[name] = f"planner error: {exc}"
                continue
            got = got.sorted()
            deferred = np.zeros(len(got), dtype=bool)
            if len(got) and params.avoid:
                spots = np.array([a[0] for a in params.avoid])
                mine = np.array([a[1] == g.name for a in params.avoid], dtype=bool)
                d = np.linalg.norm(got.positions[:, None, :] - spots[None], axis=2)
                keep = ~np.any((d <= 6 * params.avoid_radius) & mine[None], axis=1)
                deferred = np.any(d <= 6 * params.avoid_radius, axis=1)[keep]
                got = got.filter(keep)
            if len(got):
                k = min(params.whole_cloud_grasps, len(got))
                parts.append(_tag(got.top(k), planner=name, gripper=g.name, surface=-1, kind="scene",
                                  n_points=len(fg_cloud), up=upv, params=params, deferred=deferred[:k]))
        if not any(g.kind == "parallel" for g in specs):
            skipped.setdefault(name, "no parallel gripper requested")
        timings[name] = time.perf_counter() - t0
    if params.check_clearance and parts:
        from ..cloud.filters import voxel_grid

        t0 = time.perf_counter()
        obstacles = voxel_grid(c.points[fg], params.voxel_size).points if np.count_nonzero(fg) else np.zeros((0, 3))
        flagged = []
        for part in parts:  # one block per source / surface
            mask = clearance_mask(part.poses, get_gripper(part.gripper), obstacles, up=upv, params=params)
            part.meta["clear"] = mask
            flagged.append(part)
        parts = flagged
        timings["clearance"] = time.perf_counter() - t0
    grippers_used = sorted({g.name for g in specs})
    label = grippers_used[0] if len(grippers_used) == 1 else "mixed"
    info = {"surfaces": len(surfaces), "skipped": dict(skipped), "planners": list(params.planners),
            "grippers": grippers_used}
    if parts:
        merged = _rank(Grasps.concatenate(parts, method="clutter"), params)
        best = str(merged.meta["gripper"][0])
        merged = Grasps(merged.poses, merged.scores, merged.widths, method="clutter",
                        gripper=best if label != "mixed" else "mixed", meta=merged.meta, info=info)
    else:
        why = "no item surface found" if "cna" in params.planners and not surfaces else "no planner found a grasp"
        if skipped:
            why += " (skipped: " + "; ".join(f"{k}: {v}" for k, v in skipped.items()) + ")"
        merged = Grasps.empty(why, method="clutter", gripper=label, **{k: v for k, v in info.items()})
    timings["total"] = time.perf_counter() - t_start
    merged.info["timings"] = dict(timings)
    return ClutterResult(grasps=merged, surfaces=surfaces, foreground=fg, timings=timings, skipped=skipped)


def plan_clutter(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = "vacuum",
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    params: ClutterParams | None = None,
    **kwargs: Any,
) -> Grasps:
    """Ranked grasps over all items of a whole tote cloud, without segmentation.

    Parameters
    ----------
    cloud : Cloud or (N, 3) float
        The whole tote as the camera sees it (m), organized or not; NaN rows are ignored.
    gripper : str or GripperSpec
        Gripper used when ``grippers`` is not given.
    up : (3,) float
        Direction against gravity.
    rng : None, int or Generator
        Seeds PROSAC and the planners.
    params : ClutterParams, optional
        All parameters; ``**kwargs`` override fields by name (``planners=("cna", "haf")``,
        ``grippers=("vacuum", "pincher")``, ``background="planes"``...).

    Returns
    -------
    Grasps
        Best first by the clutter score; ``meta`` tags every grasp with ``source``, ``planner``,
        ``gripper``, ``surface``, ``surface_kind``, ``surface_points``, ``height`` and
        ``planner_score``; ``info`` holds ``timings``, ``skipped`` planners and the surface count.
        Empty with a reason when nothing was found, and for a scene below the minimum support:
        fewer than :data:`MIN_POINTS` = 10 distinct points on a 0.1 mm grid (repeated rows
        count once), or less than :data:`MIN_EXTENT` = 1 mm across.

    Raises
    ------
    InvalidParameterError
        An unknown parameter or a value out of range.
    InvalidCloudError, EmptyCloudError
        Points that are not an ``(N, 3)`` array, or none finite.

    References
    ----------
    Thesis section 6.2 (future work: picking from dense clutter without segmentation).
    """
    return run_clutter(cloud, gripper=gripper, up=up, rng=rng, params=params, **kwargs).grasps
