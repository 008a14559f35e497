"""HAF: Height Accumulated Features with an SVM, for top-down two-finger grasps.

>>> import graspkit
>>> grasps = graspkit.plan_grasps(cloud, method="haf", gripper="pincher")   # doctest: +SKIP

The cloud is turned into a 1 cm height grid for 13 gripper rolls at once (:mod:`.grid`); every
14 x 14 window with data gets a HAF vector from the integral images (:mod:`.features`); a trained
SVM (:mod:`.classifier`, shipped as plain arrays) scores the windows, and the smoothed best cells
become ranked grasps (:mod:`.detect`).  ``graspkit train haf`` regenerates the shipped models.

References
----------
Thesis section 3.1.1; Fischinger, Weiss and Vincze, IJRR 2015; haf_grasping (BSD-3-Clause).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._threads import LOAD_LOCK
from ..cloud.types import PointsLike, as_points
from ..errors import InvalidParameterError, ModelFileError
from ..grasp import Grasps
from ..grippers import GripperSpec, PINCHER, get_gripper
from . import plot as _plot_module  # bound before the function ``plot`` below takes the name
from .classifier import HAFClassifier, HAFModel
from .detect import HAFResult, detect
from .features import FeatureSet, default_features
from .grid import HeightGrids, height_grids
from .params import HAFDetectParams, HAFGridParams, split_params
from ..robust.options import POOL_SIZE, finish_pool, robust_options

__all__ = ["plan_haf", "run_haf", "spread_rolls", "plot", "plot_haf", "load_model", "HAFGridParams", "HAFDetectParams",
           "HAFModel",
           "HAFClassifier", "FeatureSet", "HeightGrids", "HAFResult", "height_grids", "MODEL_FILES"]

#: The figure function with all options (``result=`` to draw a :class:`HAFResult`).
plot_haf = _plot_module.plot_haf

#: Shipped models by gripper name, with the opening they were trained for (m).
MODEL_FILES = {"pincher": ("haf_svm_pincher.npz", 0.035), "wide": ("haf_svm_wide.npz", 0.085)}

_MODELS: dict[str, HAFModel] = {}

#: Fewest distinct points (0.1 mm grid) HAF plans on; the cloud must also span one grid cell.
MIN_POINTS = 10


def load_model(gripper: str | GripperSpec = "pincher", path: str | Path | None = None) -> HAFModel:
    """The trained SVM for ``gripper`` (a shipped model, cached) or the model file at ``path``.

    A gripper other than the two shipped ones gets the model trained for the closest opening.
    """
    if path is not None:
        return HAFModel.load(path)
    spec = get_gripper(gripper)
    if spec.kind != "parallel":
        raise InvalidParameterError(f"HAF plans two-finger grasps; gripper {spec.name!r} is {spec.kind!r}")
    name = spec.name if spec.name in MODEL_FILES else min(
        MODEL_FILES, key=lambda k: abs(MODEL_FILES[k][1] - spec.max_opening))
    with LOAD_LOCK:  # one load even when several threads ask at once
        if name not in _MODELS:
            ref = resources.files("graspkit") / "data" / MODEL_FILES[name][0]
            with resources.as_file(ref) as p:
                if not Path(p).is_file():
                    raise ModelFileError(f"the HAF model {p} is missing; run `graspkit train haf`")
                _MODELS[name] = HAFModel.load(p)
    return _MODELS[name]


def _resolve(gripper: GripperSpec, model: Any, features: Any) -> tuple[HAFModel, FeatureSet]:
    m = model if isinstance(model, HAFModel) else load_model(gripper, model)
    f = features if isinstance(features, FeatureSet) else (
        FeatureSet.load(features) if features is not None else default_features())
    if m.n_features != len(f):
        raise ModelFileError(f"the HAF model expects {m.n_features} features but the feature set has {len(f)}")
    return m, f


def run_haf(
    cloud: PointsLike,
    *,
    gripper: str | GripperSpec = PINCHER,
    up: Any = (0.0, 0.0, 1.0),
    model: HAFModel | str | Path | None = None,
    features: FeatureSet | str | Path | None = None,
    rng: Any = None,
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
    **params: Any,
) -> HAFResult:
    """HAF with all intermediate results (grids, tested cells, SVM values) for plots.

    Parameters are those of :func:`plan_haf`.
    """
    opts = robust_options(obstacles, imprecision, rank, mass, soft)
    spec = get_gripper(gripper)
    if spec.kind != "parallel":
        raise InvalidParameterError(f"HAF plans two-finger grasps; gripper {spec.name!r} is {spec.kind!r}")
    grid_p, det_p, rest = split_params(params)
    if rest:
        raise InvalidParameterError(
            f"unknown HAF parameter(s) {sorted(rest)}; valid: fields of HAFGridParams and HAFDetectParams, "
            "model, features")
    m, f = _resolve(spec, model, features)
    pts = as_points(cloud, name="points")
    from .._validate import check_up, support_reason

    from .._validate import as_rng

    upv = check_up(up)
    gen = as_rng(rng)
    grids = height_grids(pts, grid_p, up=upv)
    # minimum support: MIN_POINTS distinct points (0.1 mm grid), one grid cell across
    few = support_reason(pts, min_points=MIN_POINTS, min_extent=grid_p.cell_size, planner="HAF")
    if few is not None:
        g = Grasps.empty(few, method="haf", gripper=spec.name, n_points=len(pts))
        return HAFResult(grids, np.zeros(grids.shape, bool), np.full(grids.shape, np.nan),
                         np.full(grids.shape, -np.inf), g)
    robust = opts.rank == "robust"
    n_margin = int(np.ceil(opts.imprecision[0] / grid_p.cell_size - 1e-9))
    res = detect(grids, m, f, spec, search_area=grid_p.search_area, params=det_p, pool=max(POOL_SIZE, det_p.top_k),
                 fill=robust, margin_cells=n_margin)
    if len(res.grasps):
        ranked = finish_pool(res.grasps, pts, spec, opts, up=upv, rng=gen,
                             max_grasps=POOL_SIZE if robust else det_p.top_k, soft=bool(opts.soft))
        if robust and len(ranked):  # the windows the SVM accepts first, each group by p_success
            info = dict(ranked.info)
            ranked = ranked.take(np.argsort(ranked.scores <= det_p.min_score, kind="stable"))
            ranked.info = info
        res.grasps = spread_rolls(ranked, det_p.top_k) if robust else ranked
    return res


def spread_rolls(grasps: Grasps, k: int) -> Grasps:
    """The ``k`` grasps returned from a ranked list: its best half, then the best grasp of each other roll.

    A robot downstream rejects whole rolls at once (a wrist limit, the arm's reach), and a list of
    ``k`` grasps on two or three rolls fails together.  So the list is the ``k - k // 2`` best
    grasps, then the best grasp of each roll not among them (the best rolls first) up to ``k``,
    then the next best in rank order if rolls run out.  The grasps keep their rank order.
    Rolls 0 and 180 deg count as two: the same hand for the gripper, but a wrist may reach one and
    not the other.

    Parameters
    ----------
    grasps : Grasps
        Ranked, best first, with ``meta["roll"]`` (rad).
    k : int
        Most grasps returned.

    Returns
    -------
    Grasps
        At most ``k`` grasps, best first; ``info`` unchanged.
    """
    if len(grasps) <= k:
        return grasps
    roll = np.round(np.degrees(np.asarray(grasps.meta["roll"], dtype=float)), 6)
    _, first = np.unique(roll, return_index=True)
    head = np.arange(k - k // 2)
    first = np.sort(first[first >= len(head)])[: k - len(head)]
    rest = np.setdiff1d(np.arange(len(head), len(grasps)), first)[: k - len(head) - len(first)]
    info = dict(grasps.info)
    out = grasps.take(np.sort(np.concatenate([head, first, rest])))
    out.info = info
    return out


def plan_haf(
    cloud: PointsLike,
    *,
    gripper: GripperSpec = PINCHER,
    up: Any = (0.0, 0.0, 1.0),
    rng: Any = None,
    model: HAFModel | str | Path | None = None,
    features: FeatureSet | str | Path | None = None,
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
    **params: Any,
) -> Grasps:
    """Top-down two-finger grasps by Height Accumulated Features and an SVM, ranked by ``p_success``.

    Parameters
    ----------
    cloud : Cloud or (N, 3) float
        Scene or object segment (m); HAF needs no segmentation.
    gripper : GripperSpec
        A parallel gripper; the shipped SVM trained for the closest opening is used
        (``pincher`` 3.5 cm, ``wide`` 8.5 cm).
    up : (3,) float
        Direction against gravity; grasps approach along ``-up`` unless ``approach`` is given.
    rng : None, int or Generator
        Seeds the pose perturbations of ``p_success`` (detection itself is deterministic).
    model, features : optional
        A model / feature set or the path of one (default: the shipped files).
    obstacles, imprecision, rank, mass, soft
        The robust keywords of :func:`graspkit.plan_grasps`.  Windows whose hand loses the
        material when shifted by the position error are dropped (when others keep it, see
        :func:`graspkit.haf.detect.material_margin`).  The best windows after non-maximum
        suppression (up to 200; with ``rank="robust"`` those above ``min_score`` first, then the
        best below it) are passed through :func:`graspkit.robust.rank_robust`: the grasps whose
        swept hand hits ``obstacles`` are dropped, the rest sorted by ``p_success`` (ties by the
        smoothed SVM value) within two groups, the windows above ``min_score`` first, and
        :func:`spread_rolls` picks the ``top_k`` returned.  ``soft`` defaults to False.
    **params
        Fields of :class:`HAFGridParams` (``grid_shape``, ``cell_size``, ``roll_step_deg``,
        ``approach``, ``search_center``, ``search_area``, ``base_height``...) and of
        :class:`HAFDetectParams` (``top_k``, ``min_score``, ``grasp_depth``...).

    Returns
    -------
    Grasps
        Best first: x = closing direction of the roll, z = approach, position at the fingertip
        height; ``meta`` holds ``roll``, ``cell``, ``grasp_height``, ``svm_value`` and
        ``p_success``.  When no window scores above ``min_score`` (the SVM is unsure), the best
        windows are returned anyway, with ``info["unsure"]`` True and ``info["note"]``.  Empty with
        a reason when no window has material between the fingers, when every hand hits an
        obstacle, and for a cloud below the minimum support: fewer than :data:`MIN_POINTS` = 10
        distinct points on a 0.1 mm grid (repeated rows count once), or less than one grid cell
        (``cell_size``, 1 cm) across, which leaves a single height spike that carries no shape.
    """
    return run_haf(cloud, gripper=gripper, up=up, model=model, features=features, rng=rng, obstacles=obstacles,
                   imprecision=imprecision, rank=rank, mass=mass, soft=soft, **params).grasps


def plot(cloud: PointsLike, path: str | Path, *, gripper: str | GripperSpec | None = None, up: Any = (0.0, 0.0, 1.0),
         rng: Any = None, **params: Any) -> Any:
    """Figure like thesis Fig. 3.4 written to ``path`` (see :func:`graspkit.haf.plot.plot_haf`)."""
    return _plot_module.plot_haf(cloud, path, gripper=gripper if gripper is not None else "pincher", up=up, **params)
