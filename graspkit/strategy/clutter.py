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
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.spatial import cKDTree

from ..cloud.segment import euclidean_clusters
from ..cloud.types import Cloud, PointsLike, as_cloud
from ..errors import GraspkitError, InvalidParameterError, ModelFileError, UnknownMethodError
from ..grasp import Grasps
from ..grippers import GripperSpec, get_gripper
from ..workspace import Tote
from .._validate import as_rng, check_up

__all__ = ["ClutterParams", "Surface", "ClutterResult", "remove_background", "euclidean_clusters",
           "extract_surfaces", "clearance_mask", "plan_clutter", "run_clutter", "CLUTTER_PLANNERS"]

log = logging.getLogger(__name__)

#: Planners clutter mode can combine.
CLUTTER_PLANNERS = ("cna", "haf", "agile")

_KINDS = ("plane", "cylinder", "rest")


@dataclass(frozen=True)
class ClutterParams:
    """Parameters of clutter mode (metres).

    Parameters
    ----------
    planners : tuple of str
        Any of ``"cna"`` (per surface), ``"haf"`` and ``"agile"`` (whole cloud).
    grippers : tuple of str or None
        Grippers to plan for; ``None`` = the gripper passed to the planner.  CNA plans for each;
        HAF and AGILE only for the parallel ones.
    background : str
        ``"tote"`` (known tote box), ``"planes"`` (dominant floor/wall planes) or ``"none"``.
    tote_origin, tote_size, tote_east : (3,) float
        Inner floor centre, inner size (along east, north, up) and east direction of the tote in
        the cloud frame; the ARC'17 tote of :data:`graspkit.scene.ARC_TOTE` by default.
    floor_margin : float
        Points lower than this above the floor are background (sensor noise is ~1-2 mm at 0.6 m).
    wall_margin : float
        Points closer than this to a wall are background.
    voxel_size : float
        Voxel edge for clustering and surface extraction.
    cluster_tolerance : float
        Voxels closer than this are connected (a bit over ``voxel_size * sqrt(3)`` joins
        diagonal neighbours).
    min_surface_points : int
        Fewest voxels of a surface (a 3.5 cm cup covers ~40 voxels of 5 mm).
    plane_threshold : float
        Inlier distance of the plane extraction.
    max_planes : int
        Most planes extracted per cluster.
    cylinders : bool
        Also extract cylinders from what the planes leave.
    cylinder_threshold : float
        Inlier distance of the cylinder extraction.
    max_surfaces : int
        Most surfaces planned on, highest first.
    grasps_per_surface : int
        Best CNA grasps kept per surface and gripper.
    whole_cloud_grasps : int
        Best HAF / AGILE grasps kept.
    pinch_depth : float
        CNA's Pincher grasps are moved this far (m) along the approach into the material: CNA aims
        the fingertips at the surface, and under 1 cm of robot imprecision they then often stop
        above a soft item (docs/experiments.md, Evaluation).
    finger_sink : float
        Points less than this behind the fingertips do not block the fingers (soft material the
        fingers push into, m).
    check_clearance : bool
        Rank last the grasps whose tool would meet a tote wall or another point of the cloud on its
        way in (the swept volume of the cup and tool, or of the two fingers, over
        ``approach_distance`` plus the tool length); ``meta["clear"]`` says which.  They are kept:
        the test is conservative, and a blocked-looking grasp is better than none.
    clearance_margin : float
        Extra radius of the swept volume (m).
    approach_distance : float
        Pre-grasp stand-off along the approach (m), as in the robot and outcome models.
    weight_score, weight_height : float
        Weights of the normalised planner score and of the relative height in the clutter score.
    source_prior : tuple of (str, float)
        Added to the clutter score per source label (``"cna+vacuum"``...).
    avoid : tuple of ((3,) float, str)
        Spots where a gripper failed before (the robot's memory): CNA skips that gripper on every
        surface within ``avoid_radius`` of such a spot, and whole-cloud planners drop that
        gripper's grasps within ``6 * avoid_radius`` of it.
    avoid_radius : float
        How close a failed spot must be to a surface's points to rule the surface out (m).
    defer_penalty : float
        Subtracted from the clutter score of the other grippers' grasps on such a surface: they
        are tried after every other item (the second priority without risking two failures in a
        row on an item neither gripper can lift).
    cna_params, haf_params, agile_params : dict
        Extra keyword arguments for each planner.  HAF gets a grid over the whole tote (its
        ``search_area`` = the tote's floor); AGILE gets ``max_approach_angle_deg=45``.

    References
    ----------
    Thesis section 6.2.
    """

    planners: tuple[str, ...] = ("cna",)
    grippers: tuple[str, ...] | None = None
    background: str = "tote"
    tote_origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tote_size: tuple[float, float, float] = (0.60, 0.39, 0.33)
    tote_east: tuple[float, float, float] = (1.0, 0.0, 0.0)
    floor_margin: float = 0.006
    wall_margin: float = 0.012
    voxel_size: float = 0.005
    cluster_tolerance: float = 0.0095
    min_surface_points: int = 30
    plane_threshold: float = 0.004
    max_planes: int = 4
    cylinders: bool = True
    cylinder_threshold: float = 0.004
    max_surfaces: int = 24
    grasps_per_surface: int = 3
    whole_cloud_grasps: int = 20
    pinch_depth: float = 0.01
    finger_sink: float = 0.02
    check_clearance: bool = True
    clearance_margin: float = 0.003
    approach_distance: float = 0.10
    weight_score: float = 0.4
    weight_height: float = 0.6
    source_prior: tuple[tuple[str, float], ...] = (("cna+vacuum", 0.15), ("cna+pincher", 0.0),
                                                   ("haf+pincher", 0.05), ("agile+pincher", 0.05))
    avoid: tuple[tuple[tuple[float, float, float], str], ...] = ()
    avoid_radius: float = 0.01
    defer_penalty: float = 2.0
    cna_params: Mapping[str, Any] = field(default_factory=dict)
    haf_params: Mapping[str, Any] = field(default_factory=dict)
    agile_params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        planners = tuple(str(p).lower() for p in np.atleast_1d(np.asarray(self.planners, dtype=object)))
        bad = [p for p in planners if p not in CLUTTER_PLANNERS]
        if not planners or bad:
            raise InvalidParameterError(f"ClutterParams.planners must be a non-empty subset of {CLUTTER_PLANNERS}, "
                                        f"got {self.planners!r}")
        object.__setattr__(self, "planners", planners)
        if self.grippers is not None:
            grippers = tuple(str(g) for g in np.atleast_1d(np.asarray(self.grippers, dtype=object)))
            if not grippers:
                raise InvalidParameterError("ClutterParams.grippers must name at least one gripper or be None")
            for g in grippers:
                get_gripper(g)
            object.__setattr__(self, "grippers", grippers)
        if self.background not in ("tote", "planes", "none"):
            raise InvalidParameterError(f"ClutterParams.background must be 'tote', 'planes' or 'none', "
                                        f"got {self.background!r}")
        for name in ("tote_origin", "tote_size", "tote_east"):
            v = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise InvalidParameterError(f"ClutterParams.{name} must be a finite 3-vector, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if min(self.tote_size) <= 0:
            raise InvalidParameterError(f"ClutterParams.tote_size must be > 0 m, got {self.tote_size!r}")
        for name in ("floor_margin", "wall_margin", "pinch_depth", "finger_sink", "clearance_margin",
                     "approach_distance"):
            v = getattr(self, name)
            if not np.isfinite(v) or not 0 <= v <= 0.3:
                raise InvalidParameterError(f"ClutterParams.{name} must be in [0, 0.3] m, got {v!r}")
        for name in ("voxel_size", "cluster_tolerance", "plane_threshold", "cylinder_threshold"):
            v = getattr(self, name)
            if not np.isfinite(v) or not 0 < v <= 0.1:
                raise InvalidParameterError(f"ClutterParams.{name} must be in (0, 0.1] m, got {v!r}")
        for name, lo in (("min_surface_points", 3), ("max_planes", 0), ("max_surfaces", 1),
                         ("grasps_per_surface", 1), ("whole_cloud_grasps", 1)):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < lo:
                raise InvalidParameterError(f"ClutterParams.{name} must be an int >= {lo}, got {v!r}")
        for name in ("weight_score", "weight_height"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidParameterError(f"ClutterParams.{name} must be finite and >= 0, got {v!r}")
        try:
            avoid = tuple((tuple(float(x) for x in np.asarray(pos, dtype=np.float64).reshape(3)), str(g))
                          for pos, g in self.avoid)
        except (TypeError, ValueError):
            raise InvalidParameterError("ClutterParams.avoid must be pairs ((x, y, z), gripper name), "
                                        f"got {self.avoid!r}") from None
        object.__setattr__(self, "avoid", avoid)
        if not np.isfinite(self.avoid_radius) or self.avoid_radius < 0:
            raise InvalidParameterError(f"ClutterParams.avoid_radius must be >= 0 m, got {self.avoid_radius!r}")
        object.__setattr__(self, "source_prior", tuple((str(k), float(v)) for k, v in dict(self.source_prior).items()))

    @property
    def tote(self) -> Tote:
        """The tote given by ``tote_origin``, ``tote_size`` and ``tote_east`` (:class:`graspkit.workspace.Tote`)."""
        return Tote(inner_size=self.tote_size, origin=self.tote_origin, east=self.tote_east)

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> "ClutterParams":
        """Build from keyword arguments; unknown names raise :class:`InvalidParameterError`."""
        names = {f.name for f in fields(cls)}
        bad = sorted(set(kwargs) - names)
        if bad:
            raise InvalidParameterError(f"unknown clutter parameter(s) {bad}; valid: {sorted(names)}")
        return cls(**kwargs)


@dataclass(frozen=True)
class Surface:
    """One extracted surface of the tote cloud.

    Attributes
    ----------
    indices : (K,) int
        Rows of the *input* cloud on the surface.
    kind : str
        ``"plane"``, ``"cylinder"`` or ``"rest"`` (what the shape extraction left).
    cluster : int
        Euclidean cluster the surface came from.
    top : float
        Highest point of the surface above the floor (m), the 95th percentile.
    n_voxels : int
        Surface size in voxels.
    """

    indices: np.ndarray
    kind: str
    cluster: int
    top: float
    n_voxels: int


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


def heights(points: np.ndarray, up: np.ndarray, params: ClutterParams) -> np.ndarray:
    """Height of ``points`` (N, 3) above the tote floor along ``up`` (m)."""
    return params.tote.heights(points, up)


def remove_background(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), params: ClutterParams | None = None,
                      rng: None | int | np.random.Generator = None) -> np.ndarray:
    """Mask of the points that are not tote floor, tote walls or outside the tote.

    Parameters
    ----------
    points : Cloud or (N, 3) float
        The whole tote cloud (m), NaN rows allowed (never kept).
    up : (3,) float
        Direction against gravity.
    params : ClutterParams, optional
        ``background`` selects the method: the known tote box, the dominant planes, or none.
    rng : None, int or Generator
        Seeds the plane extraction of ``background="planes"``.

    Returns
    -------
    (N,) bool

    References
    ----------
    Thesis section 6.2; section 3.1.3 (PROSAC planes).
    """
    params = params or ClutterParams()
    upv = check_up(up)
    cloud = as_cloud(points)
    p = cloud.points
    finite = np.isfinite(p).all(axis=1)
    if params.background == "none":
        return finite
    if params.background == "tote":
        return params.tote.inside(p, upv, floor_margin=params.floor_margin, wall_margin=params.wall_margin)
    return _remove_planes(p, finite, upv, params, as_rng(rng))


def _remove_planes(p: np.ndarray, finite: np.ndarray, up: np.ndarray, params: ClutterParams,
                   rng: np.random.Generator) -> np.ndarray:
    """Drop large horizontal planes at the bottom and large vertical planes at the sides."""
    from ..cloud.filters import voxel_grid
    from ..cloud.sac import extract_models

    idx = np.flatnonzero(finite)
    vox = voxel_grid(p[idx], 2 * params.voxel_size, return_inverse=True)
    vp = vox.points
    keep_vox = np.ones(len(vp), dtype=bool)
    if len(vp) < 50:
        return finite
    models = extract_models(vp, "plane", n_models=6, min_inliers=max(50, int(0.05 * len(vp))),
                            threshold=2 * params.plane_threshold, rng=rng)
    floor_h = None
    for plane, mask in models:
        nrm = np.asarray(plane.normal, dtype=np.float64)
        pts = vp[mask]
        ext = np.ptp(pts - pts.mean(axis=0), axis=0)
        big = np.sort(ext)[-2] > 0.2  # a face wider than 20 cm both ways: tote, not an item
        horizontal = abs(np.dot(nrm, up)) > np.cos(np.radians(10))
        vertical = abs(np.dot(nrm, up)) < np.sin(np.radians(10))
        if big and horizontal:
            h = float(np.median(pts @ up))
            if floor_h is None or h < floor_h:
                floor_h = h
            keep_vox &= ~mask
        elif big and vertical:
            keep_vox &= ~mask
    keep = np.zeros(len(p), dtype=bool)
    keep[idx] = keep_vox[vox.inverse]
    if floor_h is not None:
        keep &= np.where(finite, np.where(finite[:, None], p, 0.0) @ up, -np.inf) > floor_h + params.floor_margin
    return keep


def extract_surfaces(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), params: ClutterParams | None = None,
                     rng: None | int | np.random.Generator = None,
                     foreground: np.ndarray | None = None) -> list[Surface]:
    """Split a tote cloud into item surfaces: background removal, clusters, planes, cylinders.

    Parameters
    ----------
    points : Cloud or (N, 3) float
        The whole tote cloud (m).
    up : (3,) float
        Direction against gravity.
    params : ClutterParams, optional
    rng : None, int or Generator
        Seeds PROSAC.
    foreground : (N,) bool, optional
        A precomputed :func:`remove_background` mask.

    Returns
    -------
    list of Surface
        Highest first, at most ``params.max_surfaces``; indices refer to the input rows.

    References
    ----------
    Thesis section 3.1.3 (PROSAC plane / cylinder), section 6.2.
    """
    from ..cloud.filters import voxel_grid
    from ..cloud.normals import estimate_normals
    from ..cloud.sac import extract_models

    params = params or ClutterParams()
    upv = check_up(up)
    gen = as_rng(rng)
    cloud = as_cloud(points)
    if foreground is None:
        foreground = remove_background(cloud, up=upv, params=params, rng=gen)
    idx = np.flatnonzero(foreground)
    if len(idx) < params.min_surface_points:
        return []
    vox = voxel_grid(cloud.points[idx], params.voxel_size, return_inverse=True)
    vp = vox.points
    inv = vox.inverse
    clusters = euclidean_clusters(vp, params.cluster_tolerance, params.min_surface_points)
    normals = None
    if params.cylinders:
        normals, _ = estimate_normals(vp, k=12, viewpoint=None, orient_to=tuple(upv))
    pieces: list[tuple[np.ndarray, str, int]] = []  # (voxel indices, kind, cluster)
    for c in range(int(clusters.max()) + 1 if len(clusters) else 0):  # one loop per cluster
        cv = np.flatnonzero(clusters == c)
        left = np.ones(len(cv), dtype=bool)
        shapes: list[tuple[np.ndarray, str]] = []
        if params.max_planes > 0 and len(cv) >= 2 * params.min_surface_points:
            for _, mask in extract_models(vp[cv], "plane", n_models=params.max_planes,
                                          min_inliers=params.min_surface_points,
                                          threshold=params.plane_threshold, rng=gen):
                shapes.append((mask, "plane"))
                left &= ~mask
        else:
            shapes.append((left.copy(), "rest"))
            left[:] = False
        if params.cylinders and np.count_nonzero(left) >= 2 * params.min_surface_points:
            sub = np.flatnonzero(left)
            try:
                cyl = extract_models(vp[cv[sub]], "cylinder", n_models=2, min_inliers=params.min_surface_points,
                                     normals=normals[cv[sub]], threshold=params.cylinder_threshold, rng=gen)
            except GraspkitError as exc:  # degenerate remainder
                log.debug("cylinder extraction skipped: %s", exc)
                cyl = []
            for _, mask in cyl:
                full = np.zeros(len(cv), dtype=bool)
                full[sub[mask]] = True
                shapes.append((full, "cylinder"))
                left &= ~full
        if np.count_nonzero(left) >= params.min_surface_points:
            shapes.append((left, "rest"))
        for mask, kind in shapes:
            members = cv[mask]
            sub_lab = euclidean_clusters(vp[members], params.cluster_tolerance, params.min_surface_points)
            for s in range(int(sub_lab.max()) + 1 if len(sub_lab) else 0):
                pieces.append((members[sub_lab == s], kind, c))
    surfaces = []
    h_vox = heights(vp, upv, params)
    for members, kind, c in pieces:
        sel = np.zeros(len(vp), dtype=bool)
        sel[members] = True
        rows = np.flatnonzero(sel[inv])
        surfaces.append(Surface(indices=idx[rows], kind=kind, cluster=int(c),
                                top=float(np.percentile(h_vox[members], 95)), n_voxels=len(members)))
    surfaces.sort(key=lambda s: -s.top)
    return surfaces[: params.max_surfaces]


def clearance_mask(poses: np.ndarray, gripper: GripperSpec, obstacles: np.ndarray, *, up: Any = (0.0, 0.0, 1.0),
                   params: ClutterParams | None = None, chunk: int = 64) -> np.ndarray:
    """Which grasps have a free path in: no cloud point and no tote wall in the tool's swept volume.

    Parameters
    ----------
    poses : (M, 4, 4) float
        Tool poses in the cloud frame (z = approach, x = closing).
    gripper : GripperSpec
    obstacles : (P, 3) float
        Points that may be in the way (the voxelised foreground of the tote).
    up : (3,) float
    params : ClutterParams, optional
        Tote geometry, ``clearance_margin`` and ``approach_distance``.
    chunk : int
        Poses per vectorised block (bounds memory; the result does not depend on it).

    Returns
    -------
    (M,) bool
        True where the path is free.

    Notes
    -----
    The swept volume runs from the TCP back along ``-z`` for ``approach_distance + tool_length``.
    The cup and its shaft are a cylinder of the cup's radius; points less than 1 cm behind the
    lip's plane are taken to be the item's own surface.  A parallel gripper sweeps its two finger boxes,
    ``finger_thickness`` wide beside a fully open hand and ``finger_depth`` deep, down to the
    fingertips.  The walls: the tool axis below the tote's rim must stay the tool's radius inside
    the inner box.
    """
    params = params or ClutterParams()
    upv = check_up(up)
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    m = len(P)
    ok = np.ones(m, dtype=bool)
    if m == 0:
        return ok
    reach = params.approach_distance + max(gripper.tool_length, gripper.finger_length)
    pad = params.clearance_margin
    if gripper.is_suction:
        radius = gripper.cup_outer_diameter / 2 + pad
    else:
        radius = gripper.max_opening / 2 + gripper.finger_thickness + pad
    # tote walls along the tool axis
    if params.background != "none":
        east, north = params.tote.axes(upv)
        steps = np.linspace(0.0, reach, 21)
        axis = P[:, None, :3, 3] - steps[None, :, None] * P[:, None, :3, 2]  # (M, S, 3)
        q = axis - np.asarray(params.tote_origin)
        below = q @ upv < params.tote_size[2]
        sx, sy, _ = params.tote_size
        inside = (np.abs(q @ east) <= sx / 2 - radius) & (np.abs(q @ north) <= sy / 2 - radius)
        ok &= ~np.any(below & ~inside, axis=1)
    pts = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    if not len(pts):
        return ok
    for a in range(0, m, chunk):  # blocks of poses, every point at once
        blk = P[a:a + chunk]
        local = np.einsum("mji,mpj->mpi", blk[:, :3, :3], pts[None] - blk[:, None, :3, 3])  # tool frame
        x, y, z = local[..., 0], local[..., 1], local[..., 2]
        if gripper.is_suction:
            hit = (z < -0.01) & (z > -reach) & (x * x + y * y < radius * radius)
        else:
            half = gripper.max_opening / 2
            in_finger = (np.abs(x) > half) & (np.abs(x) < half + gripper.finger_thickness + pad)
            hit = in_finger & (np.abs(y) < gripper.finger_depth / 2 + pad) & (z < -params.finger_sink) & (z > -reach)
        ok[a:a + chunk] &= ~np.any(hit, axis=1)
    return ok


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
            extra = {"grid_shape": (int(np.ceil(sx / 0.01)) + 16, int(np.ceil(sx / 0.01)) + 16),
                     "search_center": params.tote_origin, "search_area": (sx, sy), **extra}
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
        Empty with a reason when nothing was found.

    References
    ----------
    Thesis section 6.2 (future work: picking from dense clutter without segmentation).
    """
    return run_clutter(cloud, gripper=gripper, up=up, rng=rng, params=params, **kwargs).grasps
