"""Isolated-item trials: the thesis's test protocol, in simulation.

For each item and attempt: a fresh scene with the item in a random stable pose in the tote, a
rendered depth frame with sensor noise, the item's segment as the vision pipeline would hand it over
(with leakage), the planner's best grasp, an optional robot reachability filter, then grasp-and-lift
with robot imprecision.  Each attempt scores 0 or 1; a failure gets one of the thesis's reasons.

Every attempt draws its randomness from its own stream, seeded by ``(seed, item name, attempt)``.  The
scene, the render, the segment, the planner and the imprecision each get their own child stream.  So two
planners run with the same seed see the same scenes, and a subset of the items gives the same results
for those items.

References
----------
Thesis section 4.1.3 (10 attempts per item, binary score, the cloud exactly as vision gives it, a
failure of the arm counts as a failure), Tables 4.3-4.5 and section 5.3.
"""

from __future__ import annotations

import json
import logging
import time
import zlib
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import GraspkitError, InvalidParameterError
from ..grasp import Grasps
from ..grippers import GripperSpec, get_gripper
from . import reasons as R
from .imprecision import ImprecisionParams, perturb_poses
from .markdown import results_markdown
from .outcome import OutcomeParams, evaluate_poses
from .world import make_world

__all__ = ["ImprecisionParams", "perturb_poses", "AttemptRecord", "TrialResults", "isolated_trials",
           "resolve_items", "strategy_label", "frame_obstacles", "run_attempt"]

log = logging.getLogger(__name__)

#: ``AttemptRecord.p_success`` without a prediction.  One shared NaN object, so that records
#: compare equal (``==``) after a JSON round trip.
NO_PREDICTION = float("nan")


@dataclass
class AttemptRecord:
    """One grasp attempt of one item.

    Attributes
    ----------
    item : str
    attempt : int
    success : bool
    reason : str
        "" on success, else a thesis category.
    detail : str
    code : int
        Detail code of :mod:`graspkit.evaluate.reasons`.
    nominal_success : bool or None
        Outcome of the planned pose without imprecision (None if no grasp was executed).
    n_points : int
        Points in the segment handed to the planner.
    n_grasps : int
        Grasps the planner returned (before the robot filter).
    planner_s, robot_s, sim_s : float
        Wall time of the planner, of the robot filter, and of everything else (scene, render,
        segment, outcome), in seconds.
    pose, executed_pose : list or None
        The planned and the executed 4x4 pose (world).
    metrics : dict
        The outcome model's numbers for the executed pose.
    p_success : float
        The planner's predicted chance of success of the executed grasp (its
        ``meta["p_success"]``), NaN when the planner gives none or no grasp was executed.
    n_obstacles : int
        Obstacle points handed to the planner (0 with ``obstacles=False``).
    gripper : str
        The gripper the grasp was judged with when the planner chose it (the Picker), else "".
    """

    item: str
    attempt: int
    success: bool
    reason: str
    detail: str
    code: int
    nominal_success: bool | None = None
    n_points: int = 0
    n_grasps: int = 0
    planner_s: float = 0.0
    robot_s: float = 0.0
    sim_s: float = 0.0
    pose: list | None = None
    executed_pose: list | None = None
    metrics: dict[str, float | None] = field(default_factory=dict)
    p_success: float = NO_PREDICTION
    n_obstacles: int = 0
    gripper: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (a NaN ``p_success`` becomes None; ``gripper`` only when set)."""
        d = asdict(self)
        if not d["gripper"]:
            del d["gripper"]
        d["p_success"] = None if not np.isfinite(self.p_success) else float(self.p_success)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "AttemptRecord":
        d = dict(d)
        p = d.get("p_success")
        d["p_success"] = NO_PREDICTION if p is None or not np.isfinite(p) else float(p)
        return cls(**d)


_STRATEGY_NAMES = {"cna": "CNA", "haf": "HAF", "agile": "AGILE", "centroid": "Centroid",
                   "picker_unnamed": "Picker (no item name)"}


def strategy_label(planner: str, gripper: str) -> str:
    """Thesis-style strategy name, e.g. ``"CNA with vacuum"``, ``"HAF with Pincher"``."""
    g = {"vacuum": "vacuum", "pincher": "Pincher"}.get(gripper, gripper)
    return f"{_STRATEGY_NAMES.get(planner.lower(), planner)} with {g}"


@dataclass
class TrialResults:
    """All attempts of one strategy (planner + gripper) over a set of items.

    Attributes
    ----------
    planner, gripper : str
    attempts : int
        Attempts per item.
    seed : int
    records : list of AttemptRecord
    config : dict
        Imprecision, outcome parameters and anything else needed to reproduce the run.
    wall_s : float
        Wall time of the whole run (s).
    """

    planner: str
    gripper: str
    attempts: int
    seed: int
    records: list[AttemptRecord] = field(default_factory=list)
    config: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def label(self) -> str:
        """Strategy name, e.g. "CNA with vacuum"."""
        return strategy_label(self.planner, self.gripper)

    @property
    def items(self) -> list[str]:
        """Items in the order they were run."""
        return list(dict.fromkeys(r.item for r in self.records))

    def per_item(self) -> dict[str, float]:
        """Success % per item."""
        out: dict[str, list[bool]] = {}
        for r in self.records:
            out.setdefault(r.item, []).append(r.success)
        return {k: 100.0 * float(np.mean(v)) for k, v in out.items()}

    @property
    def average(self) -> float:
        """Mean of the per-item success % (the thesis's "Average Success")."""
        v = list(self.per_item().values())
        return float(np.mean(v)) if v else float("nan")

    def reason_counts(self) -> dict[str, int]:
        """Failures per thesis category, in the thesis's order (categories with no failure included)."""
        counts = {r: 0 for r in R.REASONS}
        for rec in self.records:
            if not rec.success:
                counts[rec.reason] = counts.get(rec.reason, 0) + 1
        return counts

    def detail_counts(self, top: int | None = None) -> list[tuple[str, str, int]]:
        """(thesis reason, kind of failure, count), most frequent first.

        A "robot imprecision" failure shows the kind of failure the perturbed pose met.
        """
        c: dict[tuple[str, int], int] = {}
        for rec in self.records:
            if not rec.success:
                c[(rec.reason, rec.code)] = c.get((rec.reason, rec.code), 0) + 1
        rows = sorted(((reason, R.short_text(k), n) for (reason, k), n in c.items()), key=lambda t: -t[2])
        return rows[:top] if top else rows

    def main_failure(self, item: str) -> str:
        """The most frequent failure reason of ``item`` ("" when it never failed)."""
        reasons = [r.reason for r in self.records if r.item == item and not r.success]
        if not reasons:
            return ""
        vals, counts = np.unique(reasons, return_counts=True)
        return str(vals[np.argmax(counts)])

    def timing(self) -> dict[str, float]:
        """Median and 95th percentile of the per-attempt times (s)."""
        out = {}
        for name in ("sim_s", "planner_s", "robot_s"):
            v = np.array([getattr(r, name) for r in self.records])
            out[f"{name}_median"] = float(np.median(v)) if len(v) else float("nan")
            out[f"{name}_p95"] = float(np.percentile(v, 95)) if len(v) else float("nan")
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary and every attempt."""
        return {
            "strategy": self.label,
            "planner": self.planner,
            "gripper": self.gripper,
            "attempts": self.attempts,
            "seed": self.seed,
            "wall_s": self.wall_s,
            "average_success": self.average,
            "per_item": self.per_item(),
            "reason_counts": self.reason_counts(),
            "timing": self.timing(),
            "config": self.config,
            "records": [r.to_dict() for r in self.records],
        }

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TrialResults":
        recs = [AttemptRecord.from_dict(r) for r in d.get("records", [])]
        return cls(planner=d["planner"], gripper=d["gripper"], attempts=int(d["attempts"]), seed=int(d["seed"]),
                   records=recs, config=dict(d.get("config", {})), wall_s=float(d.get("wall_s", 0.0)))

    def to_markdown(self) -> str:
        """The per-item table, the average and the failure counts, as markdown."""
        return results_markdown([self])


# --------------------------------------------------------------------------- helpers
def resolve_items(items: str | Sequence[str], gripper: str | GripperSpec | None = None) -> list[str]:
    """Item names from ``"all"``, ``"compatible"`` (thesis Table 4.1 for the gripper), a comma list or a list.

    Raises
    ------
    UnknownItemError
        For a name not in the catalog.
    """
    from ..scene.catalog import get_item, load_catalog

    if isinstance(items, str):
        key = items.strip().lower()
        if key == "all":
            return list(load_catalog())
        if key == "compatible":
            spec = get_gripper(gripper or "vacuum")
            flag = "vacuum" if spec.is_suction else "pincher"
            return [n for n, s in load_catalog().items() if getattr(s, flag, False)]
        items = [s.strip() for s in items.split(",") if s.strip()]
    names = [get_item(n).name for n in items]
    if not names:
        raise InvalidParameterError("items must name at least one item (or 'all' / 'compatible')")
    return names


def _planner_callable(planner: str | Callable[..., Grasps], planner_params: Mapping[str, Any]) -> tuple[str, Callable]:
    """``planner`` as ``run(cloud, spec, rng, obstacles) -> Grasps``.

    ``obstacles`` is None (not passed on) or an ``(M, 3)`` array, passed as ``obstacles=``.
    """
    if callable(planner):
        name = getattr(planner, "__name__", "custom")

        def run(cloud: Any, spec: GripperSpec, rng: np.random.Generator, obstacles: np.ndarray | None) -> Grasps:
            extra = {} if obstacles is None else {"obstacles": obstacles}
            return planner(cloud, gripper=spec, up=np.array([0.0, 0.0, 1.0]), rng=rng, **extra, **planner_params)

        return name, run
    if not isinstance(planner, str):
        raise InvalidParameterError(f"planner must be a method name or a callable, got {type(planner).__name__}")
    from ..planners import get_planner, plan_grasps

    get_planner(planner)  # fail early with UnknownMethodError

    def run_named(cloud: Any, spec: GripperSpec, rng: np.random.Generator, obstacles: np.ndarray | None) -> Grasps:
        extra = {} if obstacles is None else {"obstacles": obstacles}
        return plan_grasps(cloud, method=planner, gripper=spec, rng=rng, **extra, **planner_params)

    return planner.lower(), run_named


def frame_obstacles(frame: Any, segment_cloud: Any) -> np.ndarray:
    """The rest of the frame: every observed point of ``frame`` that is not in ``segment_cloud``.

    Parameters
    ----------
    frame : graspkit.scene.Render
        The rendered frame.
    segment_cloud : Cloud
        The item's segment from :func:`graspkit.scene.segment` (its ``"pixel"`` field names the
        frame pixels it holds, leaked border points included).

    Returns
    -------
    (M, 3) float64
        World-frame points (m), the frame of the segment: tote walls and floor and any neighbours.
    """
    valid = np.asarray(frame.valid).ravel().copy()
    valid[np.asarray(segment_cloud.fields["pixel"], dtype=np.int64)] = False
    return np.asarray(frame.cloud.points, dtype=np.float64)[valid]


def _executed_p_success(grasps: Grasps) -> float:
    """``meta["p_success"]`` of the first grasp, NaN when absent or not finite."""
    p = grasps.meta.get("p_success") if len(grasps) else None
    if p is None:
        return NO_PREDICTION
    v = float(np.asarray(p, dtype=np.float64).reshape(-1)[0])
    return v if np.isfinite(v) else NO_PREDICTION


def _robot_callable(robot: Any, spec: GripperSpec) -> Callable[[Grasps], tuple[Grasps, Grasps]] | None:
    """``robot`` as a function ``grasps -> (kept, rejected)``; None = no robot."""
    if robot is None or robot is False:
        return None
    if callable(robot):
        return lambda g: robot(g, spec)
    kwargs: dict[str, Any] = dict(robot) if isinstance(robot, Mapping) else {}
    from ..robot import filter_reachable  # lazy: pinocchio loads only when a robot is configured

    kwargs.setdefault("arm", "right" if spec.is_suction else "left")
    if "cloud2base" not in kwargs:
        try:
            from ..robot import load_workcell

            kwargs["cloud2base"] = load_workcell().tote2base
        except (ImportError, AttributeError) as exc:
            raise InvalidParameterError(
                f"robot={robot!r} needs cloud2base (tote frame in Baxter's base frame); no workcell available ({exc})"
            ) from None
    return lambda g: filter_reachable(g, **kwargs)


class _TrialContext:
    """Everything an attempt reads besides ``(item, attempt)``: sent once to each worker.

    The planner and robot-filter callables (a loaded model, a Pinocchio robot) are built on first
    use in the process that runs the attempts, and never pickled.
    """

    def __init__(self, *, seed: int, planner: Any, planner_params: Mapping[str, Any], spec: GripperSpec, robot: Any,
                 imprecision: ImprecisionParams, params: OutcomeParams, camera: Any, sensor_noise: Any,
                 leakage_px: int, obstacles: bool = True) -> None:
        self.seed, self.planner, self.planner_params, self.spec, self.robot = seed, planner, dict(planner_params), spec, robot
        self.imprecision, self.params, self.camera = imprecision, params, camera
        self.sensor_noise, self.leakage_px, self.obstacles = sensor_noise, leakage_px, bool(obstacles)
        self._runtime: tuple[Callable, Callable | None] | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_runtime": None}

    def runtime(self) -> tuple[Callable, Callable | None]:
        """``(plan, robot_filter)``, built once per process."""
        if self._runtime is None:
            self._runtime = (_planner_callable(self.planner, self.planner_params)[1],
                             _robot_callable(self.robot, self.spec))
        return self._runtime


def _attempt_task(ctx: _TrialContext, task: tuple[str, int]) -> AttemptRecord:
    """One attempt as a task of :func:`graspkit.parallel.run_tasks`."""
    plan, robot_filter = ctx.runtime()
    return run_attempt(task[0], task[1], seed=ctx.seed, plan=plan, spec=ctx.spec, robot_filter=robot_filter,
                       imprecision=ctx.imprecision, params=ctx.params, camera=ctx.camera,
                       sensor_noise=ctx.sensor_noise, leakage_px=ctx.leakage_px, obstacles=ctx.obstacles)


def _record_from_json(d: Mapping[str, Any]) -> AttemptRecord:
    return AttemptRecord.from_dict(d)


def _record_to_json(r: AttemptRecord) -> dict[str, Any]:
    return r.to_dict()


def _attempt_rngs(seed: int, item: str, attempt: int) -> list[np.random.Generator]:
    ss = np.random.SeedSequence([seed, zlib.crc32(item.encode()), attempt])
    return [np.random.default_rng(s) for s in ss.spawn(5)]


def _clean(metrics: Mapping[str, float]) -> dict[str, float | None]:
    return {k: (round(float(v), 6) if np.isfinite(v) else None) for k, v in metrics.items()}


def run_attempt(
    item: str,
    attempt: int,
    *,
    seed: int,
    plan: Callable[[Any, GripperSpec, np.random.Generator], Grasps],
    spec: GripperSpec,
    robot_filter: Callable[[Grasps], tuple[Grasps, Grasps]] | None = None,
    imprecision: ImprecisionParams = ImprecisionParams(),
    params: OutcomeParams | None = None,
    camera: Any = None,
    sensor_noise: Any = "default",
    leakage_px: int = 2,
    obstacles: bool = True,
) -> AttemptRecord:
    """One attempt of the protocol (see :func:`isolated_trials`).

    ``plan`` is called as ``plan(cloud, spec, rng, obstacles)``, ``obstacles`` being the rest of the
    frame (:func:`frame_obstacles`) or None with ``obstacles=False``.
    """
    from ..scene import make_scene, render, segment

    params = params or OutcomeParams()
    r_scene, r_render, r_seg, r_plan, r_exec = _attempt_rngs(seed, item, attempt)
    t0 = time.perf_counter()
    scene = make_scene([item], rng=r_scene)
    render_kw: dict[str, Any] = {"rng": r_render}
    if sensor_noise != "default":
        render_kw["noise"] = sensor_noise
    frame = render(scene, camera, **render_kw)
    target = scene.items[0]
    try:
        cloud = segment(frame, target.label, leakage_px=leakage_px, rng=r_seg)
        n_points = len(cloud)
    except GraspkitError as exc:  # nothing of the item visible
        cloud, n_points = None, 0
        why = str(exc)
    t_sim = time.perf_counter() - t0

    def fail(code: int, why: str, **kw: Any) -> AttemptRecord:
        return AttemptRecord(item=item, attempt=attempt, success=False, reason=R.reason_of(code),
                             detail=R.detail_text(code, {"why": why}), code=code, n_points=n_points,
                             sim_s=t_sim, **kw)

    if cloud is None or n_points == 0:
        return fail(R.T_NOT_FOUND, f"the item is not visible: {why}" if cloud is None else "empty segment")
    obs = frame_obstacles(frame, cloud) if obstacles else None
    n_obs = 0 if obs is None else len(obs)
    t_sim = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        grasps = plan(cloud, spec, r_plan, obs)
    except GraspkitError as exc:
        grasps = Grasps.empty(f"planner error: {exc}")
    t_plan = time.perf_counter() - t1
    if not len(grasps):
        return fail(R.T_NOT_FOUND, str(grasps.reason or "empty"), planner_s=t_plan, n_obstacles=n_obs)
    chosen = ""
    if grasps.gripper and grasps.gripper != spec.name:  # a planner that chooses its gripper (the Picker)
        spec, chosen = get_gripper(grasps.gripper), grasps.gripper
    t_robot = 0.0
    if robot_filter is not None:
        t2 = time.perf_counter()
        kept, rejected = robot_filter(grasps)
        t_robot = time.perf_counter() - t2
        if not len(kept):
            why = "no grasp"
            if len(rejected) and "reject_reason" in rejected.meta:
                vals, counts = np.unique(np.asarray(rejected.meta["reject_reason"]).astype(str), return_counts=True)
                why = ", ".join(f"{v}: {c}" for v, c in zip(vals, counts))
            return fail(R.T_NOT_REACHABLE, why, planner_s=t_plan, robot_s=t_robot, n_grasps=len(grasps),
                        n_obstacles=n_obs)
        best, p_pred = kept.poses[0], _executed_p_success(kept)
        if not np.isfinite(p_pred) and "source_index" in kept.meta:  # a filter that drops the planner's meta
            p_pred = _executed_p_success(grasps.take([int(np.asarray(kept.meta["source_index"])[0])]))
    else:
        best, p_pred = grasps.poses[0], _executed_p_success(grasps)
    t3 = time.perf_counter()
    executed = perturb_poses(best, imprecision, r_exec) if imprecision.enabled else best.copy()
    world = make_world(scene=scene, item_index=0, label_radius=params.label_radius)
    out = evaluate_poses(world, np.stack([best, executed]), spec, params)
    nominal, done = out.outcome(0), out.outcome(1)
    t_sim += time.perf_counter() - t3
    common = dict(item=item, attempt=attempt, nominal_success=nominal.success, n_points=n_points,
                  n_grasps=len(grasps), planner_s=t_plan, robot_s=t_robot, sim_s=t_sim,
                  pose=np.round(best, 6).tolist(), executed_pose=np.round(executed, 6).tolist(),
                  metrics=_clean(done.metrics), p_success=p_pred, n_obstacles=n_obs, gripper=chosen)
    if done.success:
        return AttemptRecord(success=True, reason="", detail=done.detail, code=R.OK, **common)
    if nominal.success:  # only the perturbation made it fail
        dpos = np.linalg.norm(executed[:3, 3] - best[:3, 3]) * 1e3
        cosang = (np.trace(best[:3, :3].T @ executed[:3, :3]) - 1) / 2
        dang = np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))
        return AttemptRecord(success=False, reason=R.IMPRECISION, code=done.code,
                             detail=f"executed {dpos:.0f} mm / {dang:.1f} deg off the planned pose: {done.detail}",
                             **common)
    return AttemptRecord(success=False, reason=nominal.reason, detail=nominal.detail, code=nominal.code, **common)


def isolated_trials(
    planner: str | Callable[..., Grasps],
    items: str | Sequence[str],
    gripper: str | GripperSpec,
    attempts: int = 10,
    *,
    rng: None | int | np.random.Generator = None,
    robot: Any = None,
    noise: ImprecisionParams | None = None,
    params: OutcomeParams | None = None,
    camera: Any = None,
    sensor_noise: Any = "default",
    leakage_px: int = 2,
    planner_params: Mapping[str, Any] | None = None,
    obstacles: bool = True,
    progress: bool | None = None,
    workers: int = 1,
    scheduler: Any = None,
    journal: Any = None,
    resume: bool = False,
) -> TrialResults:
    """Run the thesis's isolated-object test for one strategy (planner + gripper).

    Parameters
    ----------
    planner : str or callable
        A method name for :func:`graspkit.plan_grasps` (``"cna"``, ``"haf"``, ``"agile"``,
        ``"centroid"``) or ``f(cloud, *, gripper, up, rng, **planner_params) -> Grasps``.
    items : "all", "compatible", comma-separated str, or list of str
        Catalog item names.
    gripper : str or GripperSpec
        ``"vacuum"``, ``"pincher"`` or a spec.
    attempts : int
        Attempts per item (the thesis: 10).
    rng : None, int or Generator
        Seed.  The same seed gives the same scenes, renders and outcomes.
    robot : None, True, dict or callable
        None: no reachability test.  True or a dict of keyword arguments: the first grasp that
        :func:`graspkit.robot.filter_reachable` keeps is executed (arm from the gripper: vacuum =
        right, Pincher = left); none kept = "grasp not reachable".  A callable
        ``f(grasps, gripper) -> (kept, rejected)`` replaces it.
    noise : ImprecisionParams, optional
        Robot imprecision (default 1 cm mean position error, 1 deg); ``ImprecisionParams(0, 0)``
        turns it off.
    params : OutcomeParams, optional
        Outcome model constants.
    camera : graspkit.scene.Camera, optional
        Default: the scene package's camera above the tote.
    sensor_noise : NoiseParams, None or "default"
        Depth noise of the render; "default" uses the scene package's default, None none.
    leakage_px : int
        Segmentation leakage (pixels of neighbouring points picked up at the mask border).
    planner_params : dict, optional
        Extra keyword arguments for the planner.
    obstacles : bool
        Pass the planner ``obstacles=``: the rest of the rendered frame (every observed point that
        is not in the item's segment: the tote's walls and floor, any neighbours), an ``(M, 3)``
        array in the segment's frame (:func:`frame_obstacles`).  A callable planner then receives
        ``obstacles=`` too.  Recorded in ``config["obstacles"]``.
    progress : bool, optional
        Show a tqdm bar (attempts finished, by all workers); default only when stderr is a terminal.
    workers : int
        1 (default): attempts run in this process.  N: N local worker processes (``planner`` and
        ``robot`` callables must then be module-level functions).
    scheduler : None, str or dask.distributed.Client
        Run the attempts on a Dask cluster: an address such as ``"tcp://host:8786"``, ``"local"``
        (a local cluster of ``workers`` processes) or a client; needs ``graspkit[distributed]``.
    journal : path, optional
        Append-only JSONL: each attempt's record is written as soon as it finishes.
    resume : bool
        Keep the attempts already in ``journal`` (same seed and configuration) and run the others.

    Every attempt's randomness comes from ``(seed, item, attempt)`` alone, so the records are the
    same for any ``workers`` and ``scheduler`` (apart from the measured times).

    Returns
    -------
    TrialResults

    References
    ----------
    Thesis section 4.1.3 and Tables 4.3-4.5.
    """
    import hashlib
    import sys

    from ..parallel import check_workers, run_tasks

    if not isinstance(attempts, (int, np.integer)) or attempts < 1:
        raise InvalidParameterError(f"attempts must be a positive integer, got {attempts!r}")
    spec = get_gripper(gripper)
    names = resolve_items(items, spec)
    noise = ImprecisionParams() if noise is None else noise
    params = params or OutcomeParams()
    if isinstance(rng, np.random.Generator):
        seed = int(rng.integers(0, 2**31 - 1))
    elif rng is None:
        seed = int(np.random.SeedSequence().entropy % (2**31 - 1))
    else:
        seed = int(rng)
    pname, _ = _planner_callable(planner, dict(planner_params or {}))  # fails early on an unknown name
    check_workers(workers)
    if progress is None:
        progress = sys.stderr.isatty()
    results = TrialResults(planner=pname, gripper=spec.name, attempts=int(attempts), seed=seed, config={
        "imprecision": asdict(noise), "outcome_params": asdict(params), "robot": robot is not None and robot is not False,
        "leakage_px": leakage_px, "planner_params": dict(planner_params or {}), "obstacles": bool(obstacles),
    })
    ctx = _TrialContext(seed=seed, planner=planner, planner_params=dict(planner_params or {}), spec=spec, robot=robot,
                        imprecision=noise, params=params, camera=camera, sensor_noise=sensor_noise,
                        leakage_px=leakage_px, obstacles=bool(obstacles))
    tasks = [(name, k) for name in names for k in range(attempts)]
    fingerprint = hashlib.sha256(json.dumps({"planner": pname, "gripper": spec.name, "seed": seed,
                                             "config": results.config, "camera": repr(camera),
                                             "sensor_noise": repr(sensor_noise)},
                                            sort_keys=True, default=repr).encode()).hexdigest()[:16]
    t0 = time.perf_counter()
    results.records = run_tasks(_attempt_task, tasks, shared=ctx, keys=[f"{n}/{k}" for n, k in tasks],
                                workers=workers, scheduler=scheduler, journal=journal, resume=resume,
                                fingerprint=fingerprint, encode=_record_to_json, decode=_record_from_json,
                                progress=bool(progress), desc=results.label, unit="attempt")
    results.wall_s = time.perf_counter() - t0
    if log.isEnabledFor(logging.DEBUG):
        for name, pct in results.per_item().items():
            log.debug("%s: %s %.0f%%", results.label, name, pct)
    return results

