"""Clutter mode: ranked grasps over every item of a whole tote frame, without segmentation.

The thesis's planners get one item's segment from the vision pipeline (section 4.1.3).  Its
future work (section 6.2) asks for picking from dense clutter instead: a list of grasps over all
items of a tote, and emptying the tote.  :func:`plan_clutter` does that, GPD-style (candidates over
the whole scene, each checked against the whole cloud):

1. **Container.**  The tote's floor and walls are the given ``workspace``
   (:class:`graspkit.workspace.Tote`) or are found as the frame's dominant floor and wall planes
   (:mod:`graspkit.strategy.clutter_tote`).  They are background: no grasp is ever planned on them,
   and every grasp's tool point must have an item point within ``contact_radius``.
2. **Surfaces.**  The items are voxelised, split into Euclidean clusters, and each cluster into
   planes (PROSAC), cylinders and the rest; every inlier set is split again into connected pieces.
3. **Candidates.**  CNA and top-down candidates on each surface for each gripper, top-down ones on
   the item pieces too small to be a surface (a glass's rim); HAF and AGILE run on the whole item
   cloud for each two-finger gripper whose model is trained (the others are reported in
   ``info["skipped"]``).  Coplanar plane pieces that nothing lower separates are one face (an
   item's top cut apart by what lies on it): suction's mass and centre of mass, and the memory of
   a failed gripper, take the whole face.
4. **Judging** (:mod:`graspkit.strategy.clutter_rank`).  Each grasp's tool, swept from the
   pre-grasp, must clear the rest of the frame (every observed point, the extra ``obstacles``) and
   the container's walls; the others are dropped and counted in ``info["dropped"]``.  The rest get
   ``meta["p_success"]`` (:func:`graspkit.robust.p_success`) under ``imprecision``.
5. **Ranking.**  ``rank="robust"`` (default): ``p_success + weight_clutter x clutter score``.  The
   clutter score is the planner's score normalised within its source, the height in the pile and a
   prior per source; with ``weight_clutter`` = 0.1 it only reorders grasps whose chances differ by
   less than about two of the 16 perturbation samples.  ``rank="nominal"``: the clutter score alone.
   Either way the top of the pile goes first: a grasp loses up to ``cover_weight`` when the items
   within ``cover_radius`` of it rise higher (:mod:`graspkit.strategy.clutter_pile`).

Every grasp carries ``meta``: ``source`` (``"cna+vacuum"``...), ``planner``, ``gripper``,
``surface`` (index, -1 for whole-cloud planners), ``surface_kind``, ``surface_points``,
``surface_center`` (3,) and ``surface_radius`` (m; the grasp position and 0 for whole-cloud
planners), ``height`` (m above the floor), ``above`` (m: how far the items beside it rise above it),
``planner_score``, ``p_success`` and ``deferred``.
``Grasps.gripper`` is the gripper when one was asked for, or ``"mixed"``; read each grasp's
``meta["gripper"]``.

>>> import graspkit
>>> grasps = graspkit.plan_grasps(tote_cloud, method="clutter", gripper=("vacuum", "wide"))  # doctest: +SKIP
>>> grasps.meta["gripper"][0], grasps.meta["p_success"][0]  # doctest: +SKIP

References
----------
Thesis section 6.2 (future work: clutter), section 3.1.3 (CNA), sections 3.1.1-3.1.2 (HAF and
AGILE need no segmentation), Table 4.7 (CNA first); ten Pas et al., "Grasp Pose Detection in Point
Clouds" (IJRR 2017); Mahler et al., "Dex-Net 2.0" (robust ranking).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..cloud.filters import voxel_grid
from ..cloud.segment import euclidean_clusters
from ..cloud.types import Cloud, PointsLike, as_cloud, as_points
from ..collision import ObstacleIndex
from ..errors import GraspkitError, InvalidParameterError, ModelFileError, UnknownMethodError
from ..grasp import Grasps
from ..grippers import GripperSpec, get_gripper
from ..haf.params import grid_for_area
from ..workspace import Tote
from .._validate import as_rng, check_up, support_reason
from .clutter_params import CLUTTER_PLANNERS, ClutterParams
from .clutter_pile import PileMap, merge_faces
from .clutter_rank import judge_block
from .clutter_segment import Surface, extract_surfaces, remove_background
from .clutter_topdown import peak_regions, topdown_candidates
from .clutter_tote import Support, find_support

__all__ = ["ClutterParams", "Surface", "Support", "ClutterResult", "remove_background", "euclidean_clusters",
           "extract_surfaces", "find_support", "plan_clutter", "run_clutter", "CLUTTER_PLANNERS"]

log = logging.getLogger(__name__)

#: Fingertips stay this high above the floor after the pinch (m): the swept-volume margin (5 mm) plus 3 mm.
_TIP_CLEARANCE = 0.008

#: Fewest distinct points (0.1 mm grid) and smallest extent (m) of a scene clutter mode plans on.
MIN_POINTS, MIN_EXTENT = 10, 0.001


@dataclass
class ClutterResult:
    """:func:`run_clutter` with its intermediate results.

    Attributes
    ----------
    grasps : Grasps
        The judged, re-ranked grasps (best first).
    surfaces : list of Surface
        The surfaces CNA planned on, highest first.
    foreground : (N,) bool
        Input rows taken as items (not floor, wall or outside the container).
    support : Support
        The container: floor plane, walls and where they came from.
    timings : dict of str to float
        Seconds per stage (``background``, ``surfaces``, ``cna``, ``haf``, ``agile``, ``judge``, ``total``).
    skipped : dict of str to str
        Planners that could not run and why (e.g. AGILE without a model for the gripper).
    """

    grasps: Grasps
    surfaces: list[Surface]
    foreground: np.ndarray
    support: Support
    timings: dict[str, float]
    skipped: dict[str, str]


def _grippers(params: ClutterParams, gripper: GripperSpec) -> list[GripperSpec]:
    return [gripper] if params.grippers is None else [get_gripper(g) for g in params.grippers]


def _tag(grasps: Grasps, *, planner: str, gripper: str, surface: int, kind: str, n_points: int,
         support: Support, extent: tuple[np.ndarray, float] | None = None,
         deferred: bool | np.ndarray = False, above: np.ndarray | None = None) -> Grasps:
    m = len(grasps)
    centre = np.tile(extent[0], (m, 1)) if extent is not None else grasps.positions.copy()
    radius = np.full(m, extent[1] if extent is not None else 0.0)
    meta = {k: v for k, v in grasps.meta.items() if k == "p_success"}
    meta.update({
        "source": np.full(m, f"{planner}+{gripper}", dtype=object),
        "planner": np.full(m, planner, dtype=object),
        "gripper": np.full(m, gripper, dtype=object),
        "surface": np.full(m, surface, dtype=np.int64),
        "surface_kind": np.full(m, kind, dtype=object),
        "surface_points": np.full(m, n_points, dtype=np.int64),
        "height": support.heights(grasps.positions) if m else np.zeros(0),
        "planner_score": grasps.scores.copy(),
        "surface_center": centre,
        "surface_radius": radius,
        "deferred": np.broadcast_to(np.asarray(deferred, dtype=bool), (m,)).copy(),
        "above": np.zeros(m) if above is None else np.asarray(above, dtype=np.float64),
    })
    return Grasps(grasps.poses, grasps.scores, grasps.widths, method=planner, gripper=gripper, meta=meta)


def clutter_score(grasps: Grasps, params: ClutterParams) -> np.ndarray:
    """Normalised planner score per source x ``weight_score`` + relative height x ``weight_height`` + prior."""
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
    return params.weight_score * norm + params.weight_height * hrel + prior


def _faces(c: Cloud, surfaces: list[Surface], support: Support) -> list[int]:
    """Face id per surface: the pieces of one plane or cylinder of a cluster, and coplanar plane
    pieces of different clusters that nothing lower separates (:func:`merge_faces`: a binder's
    cover cut apart by the items lying on it)."""
    keys = [(s.cluster, s.group) for s in surfaces]
    uniq = sorted(set(keys))
    first = {k: i for i, k in enumerate(uniq)}
    ids = np.array([first[k] for k in keys], dtype=np.intp)
    planes = [k for k in uniq if any(s.kind == "plane" and (s.cluster, s.group) == k for s in surfaces)]
    if len(planes) < 2:
        return ids.tolist()
    pts = c.points[np.isfinite(c.points).all(axis=1)]
    frame = PileMap(pts, support.normal, support.offset, radius=0.0)
    faces = [c.points[np.concatenate([s.indices for s in surfaces if (s.cluster, s.group) == k])] for k in planes]
    merged = merge_faces(faces, frame)
    remap = {first[k]: first[planes[m]] for k, m in zip(planes, merged)}
    return [int(remap.get(i, i)) for i in ids]


def _banned_faces(c: Cloud, surfaces: list[Surface], face_of: list[int], avoid_pos: np.ndarray,
                  avoid_grip: np.ndarray, radius: float) -> dict[int, set[str]]:
    """Grippers ruled out per face: those that failed within ``radius`` of any piece of the face.
    A porous or heavy item's face stays the same item after a failed try, even where what lies
    on it cuts it into pieces."""
    out: dict[int, set[str]] = {f: set() for f in face_of}
    if not len(avoid_pos):
        return out
    for surf, f in zip(surfaces, face_of):  # one query per surface
        near = np.isfinite(cKDTree(c.points[surf.indices]).query(avoid_pos, distance_upper_bound=radius)[0])
        out[f] |= {str(x) for x in avoid_grip[near]}
    return out


def _topdown_block(points: np.ndarray, g: GripperSpec, support: Support, up: np.ndarray,
                   params: ClutterParams) -> Grasps:
    """Top-down candidates on one surface or piece; for fingers at the full pinch and a third of it."""
    got = topdown_candidates(points, g, up)
    if g.is_suction or params.pinch_depth <= 0:
        return got
    deep = _pinch(got.poses, support, up, params)
    both = np.concatenate([got.poses, got.poses])
    both[:, :3, 3] += np.r_[deep, deep / 3][:, None] * both[:, :3, 2]
    return Grasps(both, np.r_[got.scores, got.scores - 0.05], np.r_[got.widths, got.widths],
                  method=got.method, gripper=got.gripper)


def _peaks(c: Cloud, fg: np.ndarray, surfaces: list[Surface], support: Support, specs: list[GripperSpec],
           judge: "_Judge", avoid_pos: np.ndarray, avoid_grip: np.ndarray, up: np.ndarray,
           params: ClutterParams) -> None:
    """Top-down candidates on the item pieces too small to be a surface (:func:`peak_regions`)."""
    free = fg.copy()
    for surf in surfaces:
        free[surf.indices] = False
    rows = np.flatnonzero(free)
    if len(rows) < 3:
        return
    pts = c.points[rows]
    for piece in peak_regions(pts, support.heights(pts), voxel=params.voxel_size, tolerance=params.cluster_tolerance,
                              min_voxels=params.min_peak_points, max_voxels=params.min_surface_points,
                              max_regions=params.max_peaks):  # one loop per piece (at most max_peaks)
        centre = piece.mean(axis=0)
        radius = float(np.max(np.linalg.norm(piece - centre, axis=1)))
        item = judge.fg_pts[np.linalg.norm(judge.fg_pts - centre, axis=1) <= radius + params.max_item_radius]
        banned: set[str] = set()
        if len(avoid_pos):
            near = np.isfinite(cKDTree(piece).query(avoid_pos, distance_upper_bound=params.avoid_radius)[0])
            banned = {str(x) for x in avoid_grip[near]}
        for g in specs:
            if g.name not in banned:
                judge.add(_topdown_block(piece, g, support, up, params), g, item, planner="topdown", surface=-1,
                          kind="peak", n_points=len(piece), extent=(centre, radius), deferred=bool(banned))


def _rank(grasps: Grasps, params: ClutterParams) -> Grasps:
    """Robust: p_success + weight_clutter x clutter score; nominal: the clutter score; deferred last."""
    if not len(grasps):
        return grasps
    base = clutter_score(grasps, params)
    if params.rank == "robust":
        score = np.asarray(grasps.meta["p_success"], dtype=np.float64) + params.weight_clutter * base
    else:
        score = base
    score = score - params.defer_penalty * np.asarray(grasps.meta["deferred"], dtype=bool)
    above = np.asarray(grasps.meta["above"], dtype=np.float64)
    score = score - params.cover_weight * np.clip((above - params.cover_tolerance) / params.cover_span, 0.0, 1.0)
    out = Grasps(grasps.poses, score, grasps.widths, method=grasps.method, gripper=grasps.gripper,
                 meta=grasps.meta, info=grasps.info)
    return out.sorted()


def _pinch(poses: np.ndarray, support: Support, up: np.ndarray, params: ClutterParams) -> np.ndarray:
    """How far (m) each two-finger grasp goes into the material: ``pinch_depth``, but the fingertips
    stay ``_TIP_CLEARANCE`` above the floor (a thin item on the floor gets a shallower pinch)."""
    h = support.heights(poses[:, :3, 3])
    down = np.maximum(-(poses[:, :3, 2] @ up), 0.3)  # how much of the move is downwards
    return np.clip((h - _TIP_CLEARANCE) / down, 0.0, params.pinch_depth)


def _resolve(params: ClutterParams | None, kwargs: dict[str, Any]) -> ClutterParams:
    params = params or ClutterParams()
    names = {f.name for f in fields(ClutterParams)}
    bad = sorted(set(kwargs) - names)
    if bad:
        raise InvalidParameterError(f"unknown clutter parameter(s) {bad}; valid: {sorted(names)}")
    return replace(params, **kwargs) if kwargs else params


def _frame_index(c: Cloud, obstacles: Any, params: ClutterParams) -> ObstacleIndex:
    """Every observed point of the frame (voxelised) and the extra obstacles, binned once."""
    pts = c.points[np.isfinite(c.points).all(axis=1)]
    pts = voxel_grid(pts, params.voxel_size).points if len(pts) else np.zeros((0, 3))
    if obstacles is not None:
        extra = np.asarray(getattr(obstacles, "points", obstacles), dtype=np.float64)
        if extra.size and (extra.ndim != 2 or extra.shape[1] != 3):
            raise InvalidParameterError(f"obstacles must be an (M, 3) array in the cloud frame, got shape {extra.shape}")
        pts = np.concatenate([pts, extra.reshape(-1, 3)])
    return ObstacleIndex(pts, 0.02)


class _Judge:
    """Judges candidate blocks against one frame and collects them."""

    def __init__(self, c: Cloud, fg: np.ndarray, support: Support, index: ObstacleIndex, up: np.ndarray,
                 params: ClutterParams, rng: np.random.Generator, *, mass: float | None = None,
                 soft: bool = False) -> None:
        self.mass, self.soft = mass, bool(soft)
        self.fg_pts = c.points[fg]
        self.fg_tree = cKDTree(self.fg_pts) if len(self.fg_pts) else None
        self.support, self.index, self.up, self.params, self.rng = support, index, up, params, rng
        self.parts: list[Grasps] = []
        self.dropped: dict[str, int] = {}
        self.floor = -support.offset * float(support.normal @ up)
        self.pile = PileMap(self.fg_pts, support.normal, support.offset, radius=params.cover_radius)

    def _near_items(self, grasps: Grasps) -> np.ndarray:
        """Grasps whose tool point has an item point within ``contact_radius`` (never the floor)."""
        if self.fg_tree is None:
            return np.zeros(len(grasps), dtype=bool)
        d, _ = self.fg_tree.query(grasps.positions, distance_upper_bound=self.params.contact_radius)
        return np.isfinite(d)

    def add(self, grasps: Grasps, g: GripperSpec, item: np.ndarray | None, **tag: Any) -> None:
        if not len(grasps):
            return
        on_item = self._near_items(grasps)
        if not on_item.all():
            self.dropped["not on an item"] = self.dropped.get("not on an item", 0) + int((~on_item).sum())
            grasps = grasps.filter(on_item)
            for key in ("deferred",):
                if isinstance(tag.get(key), np.ndarray):
                    tag[key] = tag[key][on_item]
        if not len(grasps):
            return
        if item is None:  # whole-cloud planners: the item points near the grasps
            near = self.fg_tree.query_ball_point(grasps.positions, r=0.08)
            rows = np.unique(np.concatenate([np.asarray(n, dtype=np.intp) for n in near]))
            item = self.fg_pts[rows]
        before = np.arange(len(grasps))
        judged, dropped = judge_block(grasps.with_meta(_row=before), g, item, self.index, self.support.walls,
                                      up=self.up, params=self.params, rng=self.rng, floor_height=self.floor,
                                      mass=self.mass, soft=self.soft)
        for k, v in dropped.items():
            self.dropped[k] = self.dropped.get(k, 0) + v
        if len(judged):
            rows = np.asarray(judged.meta["_row"], dtype=np.intp)
            if isinstance(tag.get("deferred"), np.ndarray):
                tag["deferred"] = tag["deferred"][rows]
            back = 0.0 if g.is_suction else self.params.pinch_depth  # the fingertips' pinch below the top
            above = self.pile.above(judged.positions - back * judged.poses[:, :3, 2])
            self.parts.append(_tag(judged, gripper=g.name, support=self.support, above=above, **tag))


def run_clutter(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = "vacuum",
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    params: ClutterParams | None = None,
    obstacles: Any = None,
    workspace: Tote | None = None,
    mass: float | None = None,
    soft: bool = False,
    **kwargs: Any,
) -> ClutterResult:
    """Clutter mode with its surfaces, support, timings and skipped planners (see :func:`plan_clutter`)."""
    from ..planners import plan_grasps

    t_start = time.perf_counter()
    params = _resolve(params, kwargs)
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
        return ClutterResult(grasps=g, surfaces=[], foreground=np.zeros(len(c), bool),
                             support=Support(np.zeros(len(c), bool), upv.copy(), 0.0, None, "none"), timings=timings,
                             skipped=skipped)
    t0 = time.perf_counter()
    support = find_support(c, up=upv, params=params, workspace=workspace, rng=gen)
    fg = support.foreground
    index = _frame_index(c, obstacles, params)
    timings["background"] = time.perf_counter() - t0
    judge = _Judge(c, fg, support, index, upv, params, gen, mass=mass, soft=soft)
    surfaces: list[Surface] = []
    specs = _grippers(params, spec)
    avoid_pos = np.array([a[0] for a in params.avoid]).reshape(-1, 3)
    avoid_grip = np.array([a[1] for a in params.avoid], dtype=object)
    if "cna" in params.planners or "topdown" in params.planners:
        t0 = time.perf_counter()
        surfaces = extract_surfaces(c, up=upv, params=params, rng=gen, foreground=fg, support_heights=support.heights)
        timings["surfaces"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        face_of = _faces(c, surfaces, support)
        face_banned = _banned_faces(c, surfaces, face_of, avoid_pos, avoid_grip, params.avoid_radius)
        clusters: dict[int, list[np.ndarray]] = {}
        groups: dict[int, list[np.ndarray]] = {}
        for surf, f in zip(surfaces, face_of):
            clusters.setdefault(surf.cluster, []).append(surf.indices)
            groups.setdefault(f, []).append(surf.indices)
        for k, surf in enumerate(surfaces):  # one loop per extracted surface
            seg = Cloud(c.points[surf.indices], viewpoint=c.viewpoint)
            centre = seg.points.mean(axis=0)
            extent = (centre, float(np.percentile(np.linalg.norm(seg.points - centre, axis=1), 95)))
            mates = c.points[np.concatenate(clusters[surf.cluster])]
            item = mates[np.linalg.norm(mates - centre, axis=1) <= extent[1] + params.max_item_radius]
            # the whole face this piece is part of (an item's top cut into pieces by what lies on it):
            # suction's centre of mass and mass come from the whole face, not the piece
            face = groups[face_of[k]]
            if len(face) > 1:
                item = np.concatenate([item, c.points[np.concatenate(face)]])
            shape = {"plane": "plane", "cylinder": "cylinder"}.get(surf.kind, "auto")
            banned = face_banned[face_of[k]]
            deferred = bool(banned)
            for g in specs if "cna" in params.planners else ():
                if g.name in banned:
                    continue
                try:
                    got = plan_grasps(seg, method="cna", gripper=g, rng=gen, up=upv,
                                      **{"shape": shape, **dict(params.cna_params)})
                except GraspkitError as exc:
                    log.debug("CNA on surface %d failed: %s", k, exc)
                    continue
                if len(got) and not g.is_suction and params.pinch_depth > 0:
                    poses = got.poses.copy()
                    poses[:, :3, 3] += _pinch(poses, support, upv, params)[:, None] * poses[:, :3, 2]
                    got = Grasps(poses, got.scores, got.widths, method=got.method, gripper=got.gripper)
                judge.add(got.top(params.grasps_per_surface), g, item, planner="cna", surface=k, kind=surf.kind,
                          n_points=len(surf.indices), extent=extent, deferred=deferred)
            if "topdown" in params.planners:
                for g in specs:
                    if g.name in banned:
                        continue
                    judge.add(_topdown_block(seg.points, g, support, upv, params), g, item, planner="topdown", surface=k, kind=surf.kind,
                              n_points=len(surf.indices), extent=extent, deferred=deferred)
        if "topdown" in params.planners and params.max_peaks > 0:
            _peaks(c, fg, surfaces, support, specs, judge, avoid_pos, avoid_grip, upv, params)
        timings["cna"] = time.perf_counter() - t0
    fg_cloud = Cloud(c.points[fg], viewpoint=c.viewpoint) if np.count_nonzero(fg) else None
    for name in ("haf", "agile"):
        if name not in params.planners:
            continue
        t0 = time.perf_counter()
        extra = dict(params.haf_params if name == "haf" else params.agile_params)
        if name == "haf" and fg_cloud is not None:
            lo, hi = fg_cloud.points.min(axis=0), fg_cloud.points.max(axis=0)
            extra = {**grid_for_area((lo + hi) / 2, np.maximum(hi - lo, 0.02)[:2]), **extra}
        elif name == "agile":  # in a tote the hand comes from above: side approaches would sweep through the walls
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
                skipped[f"{name}+{g.name}"] = str(exc)
                log.info("clutter mode: %s+%s skipped (%s)", name, g.name, exc)
                continue
            except GraspkitError as exc:
                skipped[f"{name}+{g.name}"] = f"planner error: {exc}"
                continue
            got = Grasps(got.poses, got.scores, got.widths, method=got.method, gripper=got.gripper).sorted()
            deferred = np.zeros(len(got), dtype=bool)
            if len(got) and len(avoid_pos):
                mine = avoid_grip == g.name
                d = np.linalg.norm(got.positions[:, None, :] - avoid_pos[None], axis=2)
                keep = ~np.any((d <= 6 * params.avoid_radius) & mine[None], axis=1)
                deferred = np.any(d <= 6 * params.avoid_radius, axis=1)[keep]
                got = got.filter(keep)
            k = min(params.whole_cloud_grasps, len(got))
            judge.add(got.top(k), g, None, planner=name, surface=-1, kind="scene", n_points=len(fg_cloud),
                      deferred=deferred[:k])
        if not any(g.kind == "parallel" for g in specs):
            skipped.setdefault(name, "no parallel gripper requested")
        timings[name] = time.perf_counter() - t0
    parts = judge.parts
    grippers_used = sorted({g.name for g in specs})
    label = grippers_used[0] if len(grippers_used) == 1 else "mixed"
    info = {"surfaces": len(surfaces), "skipped": dict(skipped), "planners": list(params.planners),
            "grippers": [g.name for g in specs], "dropped": dict(judge.dropped), "support": support.source,
            "imprecision": list(params.imprecision), "ranking": params.rank}
    if parts:
        merged = _rank(Grasps.concatenate(parts, method="clutter"), params)
        merged = Grasps(merged.poses, merged.scores, merged.widths, method="clutter", gripper=label,
                        meta=merged.meta, info=info)
    else:
        if not np.count_nonzero(fg):
            why = "no item points (everything is floor or wall)"
        elif "cna" in params.planners and not surfaces and len(params.planners) == 1:
            why = "no item surface found"
        elif judge.dropped:
            why = f"every grasp was dropped ({judge.dropped})"
        else:
            why = "no planner found a grasp"
        if skipped:
            why += " (skipped: " + "; ".join(f"{k}: {v}" for k, v in skipped.items()) + ")"
        merged = Grasps.empty(why, method="clutter", gripper=label, **info)
    timings["total"] = time.perf_counter() - t_start
    merged.info["timings"] = dict(timings)
    return ClutterResult(grasps=merged, surfaces=surfaces, foreground=fg, support=support, timings=timings,
                         skipped=skipped)


def plan_clutter(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = "vacuum",
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    params: ClutterParams | None = None,
    obstacles: Any = None,
    workspace: Tote | None = None,
    mass: float | None = None,
    soft: bool = False,
    **kwargs: Any,
) -> Grasps:
    """Ranked grasps over all items of a whole tote frame, without segmentation.

    Parameters
    ----------
    cloud : Cloud or (N, 3) float
        The whole tote as the camera sees it (m), organized or not; NaN rows are ignored.
    gripper : str or GripperSpec
        Gripper used when ``grippers`` is not given.  ``plan_grasps(..., gripper=("vacuum",
        "wide"))`` passes a tuple as ``grippers``; its default is ``("vacuum", "pincher")``.
    up : (3,) float
        Direction against gravity.
    rng : None, int or Generator
        Seeds PROSAC, the planners and the perturbations of ``p_success``.
    params : ClutterParams, optional
        All parameters; ``**kwargs`` override fields by name (``planners=("cna", "haf")``,
        ``grippers=("vacuum", "wide")``, ``imprecision=(0.01, 2.0)``, ``rank="nominal"``...).
    obstacles : (M, 3) float, optional
        Known obstacle points besides the frame's own (cloud frame, m).
    workspace : graspkit.workspace.Tote, optional
        The container in the cloud frame; default: found from the frame (``background="auto"``).
    mass : float, optional
        Item mass (kg) for every suction grasp's wrench; default estimated per surface.
    soft : bool
        Score two-finger grasps with the soft-pinch model (every item is taken as soft).

    Returns
    -------
    Grasps
        Best first; ``meta`` tags every grasp with ``source``, ``planner``, ``gripper``,
        ``surface``, ``height``, ``planner_score``, ``p_success``...; ``info`` holds ``timings``,
        ``skipped`` planners, ``dropped`` grasps per reason, the ``support`` source and the surface
        count.  Empty with a reason when nothing was found, and for a scene below the minimum support:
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
    return run_clutter(cloud, gripper=gripper, up=up, rng=rng, params=params, obstacles=obstacles,
                       workspace=workspace, mass=mass, soft=soft, **kwargs).grasps
