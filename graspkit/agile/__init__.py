"""AGILE: antipodal hand search with HOG + SVM classification, and handles.

>>> import graspkit
>>> grasps = graspkit.plan_grasps(cloud, method="agile", gripper="pincher")   # doctest: +SKIP

Samples of the cloud get a local frame from a Taubin quadric (:mod:`.frames`); around each,
two-finger hands are searched at several orientations about the curvature axis and finger
placements (:mod:`.candidates`); hands are labelled antipodal by friction cones
(:mod:`.antipodal`), described by the HOG of their grasp image (:mod:`.descriptors`) and scored
by a linear SVM (:mod:`.classifier`, shipped as plain arrays); aligned hands form handles
(:mod:`.handles`).  ``graspkit train agile`` regenerates the shipped models.

References
----------
Thesis section 3.1.2, Figs. 3.5-3.6; ten Pas and Platt, "Using geometry to detect grasp poses in
3D point clouds", ISRR 2015; agile_grasp and gpd (BSD-2-Clause, A. ten Pas).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._threads import LOAD_LOCK
from ..cloud.types import PointsLike, as_cloud, as_points
from ..errors import InvalidParameterError, ModelFileError
from ..grasp import Grasps
from ..grippers import PINCHER, GripperSpec, get_gripper
from .classifier import AgileClassifier, AgileModel
from .candidates import Hands, hand_geometry
from .detect import AgileResult, HandSearch, detect
from .frames import LocalFrames
from .handles import find_handles
from ..robust.options import finish_pool, robust_options
from .params import (AntipodalParams, CandidateParams, DescriptorParams, DetectParams, FrameParams,
                     HandleParams, split_params)

__all__ = ["plan_agile", "run_agile", "plot", "load_model", "MODEL_FILES", "AgileModel", "AgileClassifier", "AgileResult",
           "FrameParams", "CandidateParams", "AntipodalParams", "DescriptorParams", "HandleParams", "DetectParams"]

#: Shipped models by gripper name, with the opening they were trained for (m).
MODEL_FILES = {"pincher": ("agile_svm_pincher.npz", 0.035), "agile": ("agile_svm_agile.npz", 0.07),
               "wide": ("agile_svm_wide.npz", 0.085)}

_MODELS: dict[str, AgileModel] = {}

#: Fewest distinct points AGILE plans on, counted on its ``voxel_size`` grid (the points it keeps),
#: and the smallest extent (m) of the cloud.
MIN_POINTS, MIN_EXTENT = 10, 0.001


def load_model(gripper: str | GripperSpec = "pincher", path: str | Path | None = None) -> AgileModel:
    """The trained SVM for ``gripper`` (shipped, cached) or the model file at ``path``.

    ``pincher``, ``agile`` and ``wide`` have their own model (:data:`MODEL_FILES`); any other
    gripper gets the model trained for the closest opening.
    """
    if path is not None:
        return AgileModel.load(path)
    spec = get_gripper(gripper)
    name = spec.name if spec.name in MODEL_FILES else min(
        MODEL_FILES, key=lambda k: abs(MODEL_FILES[k][1] - spec.max_opening))
    with LOAD_LOCK:  # one load even when several threads ask at once
        if name not in _MODELS:
            ref = resources.files("graspkit") / "data" / MODEL_FILES[name][0]
            with resources.as_file(ref) as p:
                if not Path(p).is_file():
                    raise ModelFileError(f"the AGILE model {p} is missing; run `graspkit train agile`")
                _MODELS[name] = AgileModel.load(p)
    return _MODELS[name]


def _unsupported(points: np.ndarray, spec: GripperSpec, cp: CandidateParams, reason: str) -> AgileResult:
    """The result for a cloud below the minimum support: no samples, no hands, no grasp."""
    z3 = np.zeros((0, 3))
    frames = LocalFrames(z3, z3, z3, z3, np.zeros((0, 2)), np.zeros(0, bool))
    search = HandSearch(points, np.full(points.shape, np.nan), frames, Hands.empty(hand_geometry(spec, cp)),
                        np.zeros(0, np.int64), points)
    g = Grasps.empty(reason, method="agile", gripper=spec.name, n_points=len(points))
    return AgileResult(search, np.zeros(0), np.zeros(0, bool), find_handles(z3, z3, z3), g)


def run_agile(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = PINCHER,
    up: Any = (0.0, 0.0, 1.0),
    rng: Any = None,
    model: AgileModel | str | Path | None = None,
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
    **params: Any,
) -> AgileResult:
    """AGILE with all intermediate results (frames, hands, antipodal labels, SVM values, handles).

    Parameters are those of :func:`plan_agile`.
    """
    from .._validate import as_rng

    opts = robust_options(obstacles, imprecision, rank, mass, soft)
    spec = get_gripper(gripper)
    if spec.kind != "parallel":
        raise InvalidParameterError(f"AGILE plans two-finger grasps; gripper {spec.name!r} is {spec.kind!r}")
    stages, rest = split_params(params)
    if rest:
        raise InvalidParameterError(
            f"unknown AGILE parameter(s) {sorted(rest)}; valid: fields of FrameParams, CandidateParams, "
            "AntipodalParams, DescriptorParams, HandleParams, DetectParams, and model")
    fp, cp, ap, dsp, hp, dp = stages
    m = model if isinstance(model, AgileModel) else load_model(spec, model)
    if "descriptor" not in params and not any(k in params for k in ("image_size", "cell_size", "block_size",
                                                                     "orientations")):
        dsp = m.descriptor
    c = as_cloud(cloud, name="points")
    from .._validate import SUPPORT_RESOLUTION, check_up, support_reason

    upv = check_up(up)
    gen = as_rng(rng)
    # minimum support: MIN_POINTS distinct points on the voxel grid, MIN_EXTENT across
    pts = as_points(c, name="points", warn_units=False)
    few = support_reason(pts, min_points=MIN_POINTS, min_extent=MIN_EXTENT, planner="AGILE",
                         resolution=dp.voxel_size if dp.voxel_size is not None else SUPPORT_RESOLUTION)
    if few is not None:
        return _unsupported(pts, spec, cp, few)
    res = detect(c, spec, m, up=upv, rng=gen, frame_params=fp, candidate_params=cp, antipodal_params=ap,
                 descriptor_params=dsp, handle_params=hp, detect_params=dp, obstacles=opts.obstacles)
    early = dict(res.grasps.info.get("dropped", {}))
    if len(res.grasps):
        # ranked on the cloud the hands were searched in (the 5 mm one): what the hands were checked against
        res.grasps = finish_pool(res.grasps, res.search.hand_points, spec, opts, up=upv, rng=gen,
                                 max_grasps=dp.max_grasps, soft=bool(opts.soft))
    best = float(res.grasps.meta["p_success"][0]) if len(res.grasps) and "p_success" in res.grasps.meta else 0.0
    # in a tote (obstacles known): no hand left, or a steep one with a low chance, loses to a pinch
    steep = bool(len(res.grasps)) and res.grasps.approaches[0] @ -upv < np.cos(np.radians(dp.pinch_tilt_deg))
    weak = not len(res.grasps) or (best < dp.pinch_below and steep)
    if dp.pinch_fallback and opts.obstacles is not None and weak:
        res.grasps = _pinch_fallback(res, spec, opts, upv, gen, dp.max_grasps, early, best)
    late = res.grasps.info.get("dropped", {})
    res.grasps.info["dropped"] = {k: early.get(k, 0) + late.get(k, 0) for k in sorted({*early, *late})}
    return res


def _pinch_fallback(res: AgileResult, spec: GripperSpec, opts: Any, up: np.ndarray, rng: np.random.Generator,
                    max_grasps: int, early: dict[str, int], best: float) -> Grasps:
    """The top-down pinches of :mod:`.pinch` ranked by the soft pinch model, when the best one's
    ``p_success`` beats ``best`` (the best hand's); else the hands (or the empty result) as they are."""
    from .pinch import pinch_grasps, support_height

    why = str(res.grasps.reason) if not len(res.grasps) else f"the best hand's p_success is {best:.2f}"
    floor = None if opts.obstacles is None else support_height(res.search.points, opts.obstacles.points, up)
    pool = pinch_grasps(res.search.points, spec, up=up, imprecision=opts.imprecision, rng=rng,
                        max_grasps=max_grasps, reason=why, floor_height=floor)
    if not len(pool):
        return res.grasps
    pool.info = {**{k: v for k, v in res.grasps.info.items() if k not in ("reason", "dropped")}, **pool.info}
    out = finish_pool(pool, res.search.points, spec, opts, up=up, rng=rng, max_grasps=max_grasps, soft=True,
                      floor_height=floor)
    if not len(out) or float(out.meta["p_success"][0]) <= best:
        return res.grasps
    return out


def plan_agile(
    cloud: PointsLike,
    *,
    gripper: GripperSpec = PINCHER,
    up: Any = (0.0, 0.0, 1.0),
    rng: Any = None,
    model: AgileModel | str | Path | None = None,
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
    **params: Any,
) -> Grasps:
    """6-DoF two-finger grasps by antipodal hand search, HOG + SVM, and handles, ranked by ``p_success``.

    Parameters
    ----------
    cloud : Cloud or (N, 3) float
        Object segment or scene (m).  An organized cloud is taken to be in the camera frame.
    gripper : GripperSpec
        A parallel gripper (``pincher`` 3.5 cm, ``agile`` 9 cm hand, ``wide`` 8.5 cm, or a custom
        spec); a shipped gripper's own SVM scores the hands, a custom spec gets the one trained for
        the closest opening.
    up : (3,) float
        Direction against gravity (used by ``max_approach_angle_deg`` and normal orientation).
    rng : None, int or Generator
        Seeds the sampling: the same seed gives the same grasps.
    model : AgileModel or path, optional
        A model instead of the shipped one.
    obstacles, imprecision, rank, mass, soft
        The robust keywords of :func:`graspkit.plan_grasps`.  The ranked hands (up to
        ``max_grasps``, 200) go through :func:`graspkit.robust.rank_robust` once: every hand whose
        whole swept tool (the Pincher's 35 cm fingers, palm and wrist, from 10 cm back) hits
        ``obstacles`` is dropped, not ranked, so a tilted or side approach is kept only where it
        clears the tote; the rest are sorted by ``p_success``, ties by the AGILE score.
        ``soft`` defaults to False.
    **params
        Fields of :class:`DetectParams` (``num_samples`` = 2000, ``voxel_size``, ``viewpoint``,
        ``min_score``, ``antipodal_filter``, ``workspace``, ``max_approach_angle_deg``,
        ``max_grasps``), :class:`CandidateParams` (``num_orientations``, ``num_placements``,
        ``init_bite``, ``max_depth``, ...), :class:`AntipodalParams`, or whole stage objects
        ``frames=``, ``candidates=``, ``antipodal=``, ``handles=``, ``detect=``.

    Returns
    -------
    Grasps
        Handles first, then single hands by SVM value; x = closing, z = approach into the
        object, origin = midpoint between the fingertips, ``widths`` = enclosed extent;
        ``meta["handle_id"]`` (-1 for single hands) and ``meta["p_success"]``;
        ``info["dropped"]`` counts the hands dropped by obstacle collisions.  Empty with a reason
        when no hand passes,
        and for a cloud below the minimum support: fewer than :data:`MIN_POINTS` = 10 distinct
        points on the ``voxel_size`` grid (3 mm; 0.1 mm with ``voxel_size=None``; repeated
        rows count once), or less than :data:`MIN_EXTENT` = 1 mm across.

    Raises
    ------
    InvalidParameterError
        An unknown parameter, a value out of range, or a gripper that is not parallel.
    InvalidCloudError, EmptyCloudError
        Points that are not an ``(N, 3)`` array, or none finite.

    References
    ----------
    Thesis section 3.1.2.
    """
    c = as_cloud(cloud, name="points")
    return run_agile(c, gripper=gripper, up=up, rng=rng, model=model, obstacles=obstacles, imprecision=imprecision,
                     rank=rank, mass=mass, soft=soft, **params).grasps


def plot(cloud: PointsLike, path: str | Path, *, gripper: str | GripperSpec | None = None, up: Any = (0.0, 0.0, 1.0),
         rng: Any = None, **params: Any) -> Any:
    """The cloud with the ranked hands and handles, written to ``path`` (see :func:`graspkit.agile.plot.plot_agile`)."""
    from .plot import plot_agile

    return plot_agile(cloud, path, gripper=gripper if gripper is not None else "pincher", up=up, rng=rng, **params)
