"""AGILE against HAF with the ``wide`` gripper, on Baxter and on the free-wrist UR5 (the ``future`` stage).

The thesis's Table 1.2 could only argue the comparison: with the 3.5 cm Pincher almost no item
fits.  :func:`run_future` measures it with the ``wide`` gripper (8.5 cm opening), for each planner
and each robot judge:

* **isolated items**: :func:`graspkit.evaluate.isolated_trials` on the items the ``wide`` gripper is
  compatible with, the tote (the rest of the frame) passed to the planner as ``obstacles``;
* **clutter**: the tote-emptying harness :func:`graspkit.experiments.clear_tote.clear_tote` on a few
  seeded totes, the planner alone in clutter mode on the whole frame (``planners=(name,)``).

The robot judges are ``"none"`` (no arm), ``"baxter"`` (the left arm with the thesis's
perpendicular mount carrying ``wide``, grasps re-rolled by ``compensate_roll(method="general")``
then :func:`graspkit.robot.filter_reachable`) and ``"ur5"`` (``filter_reachable(...,
robot="ur5")`` in its own work cell).  The executed grasp is the first one the judge keeps.

Each planner call is made once per input: the three judges see the same scenes and the same random
streams (seeded by item and attempt, or by tote), so a planner's result on an input is cached with
the state of its random stream and replayed, and the judges differ only by the robot filter.

References
----------
Thesis Table 1.2, chapter 6 (a wider gripper, a free wrist, dense clutter), section 5.3.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Callable, Sequence

import numpy as np

from ..grasp import Grasps
from ..grippers import GripperSpec, get_gripper

__all__ = ["FUTURE_PLANNERS", "FUTURE_ROBOTS", "ROBOT_LABELS", "PlanCache", "reach_filter", "ReachPolicy",
           "future_isolated", "future_clutter", "run_future"]

#: The compared planners.
FUTURE_PLANNERS = ("agile", "haf")

#: The robot judges: no arm, Baxter (thesis mount, roll compensation), the free-wrist UR5.
FUTURE_ROBOTS = ("none", "baxter", "ur5")

#: How the pages name the judges.
ROBOT_LABELS = {"none": "no robot filter", "baxter": "Baxter left arm, thesis mount, roll compensation",
                "ur5": "UR5 (free wrist)"}

_GRIPPER = "wide"


# --------------------------------------------------------------------------- one planner call per input
class PlanCache:
    """Planner results keyed by their input and the random stream's state, replayed exactly.

    :meth:`run` computes ``fn()`` once per key; a repeated key returns the stored result and sets
    the generator to the state it had after the first call, so what follows draws the same numbers.
    ``calls`` logs each computed call: grasps returned, wall time, the reason when empty.
    """

    def __init__(self) -> None:
        self._store: dict[str, tuple[Any, dict[str, Any]]] = {}
        self.calls: list[dict[str, Any]] = []

    @staticmethod
    def key(arrays: Sequence[Any], rng: np.random.Generator, extra: Any = "") -> str:
        """A digest of ``arrays`` (their bytes and shapes), ``extra``'s repr and ``rng``'s state."""
        h = hashlib.sha256()
        for a in arrays:
            arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
            h.update(repr(arr.shape).encode())
            h.update(arr.tobytes())
        h.update(repr(extra).encode())
        h.update(json.dumps(rng.bit_generator.state, sort_keys=True, default=str).encode())
        return h.hexdigest()

    def run(self, key: str, fn: Callable[[], Any], rng: np.random.Generator) -> Any:
        """``fn()``, or its stored result for ``key`` (``rng`` then moved to its post-call state)."""
        if key in self._store:
            out, state = self._store[key]
            rng.bit_generator.state = state
            return out
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        grasps = out[0] if isinstance(out, tuple) else out
        self.calls.append({"n": len(grasps), "time_s": dt, "reason": "" if len(grasps) else str(grasps.reason)})
        self._store[key] = (out, rng.bit_generator.state)
        return out


def _cached_planner(method: str, cache: PlanCache) -> Callable[..., Grasps]:
    """``plan_grasps(method)`` as an :func:`~graspkit.evaluate.isolated_trials` planner, through ``cache``."""
    from ..cloud.types import as_points
    from ..planners import plan_grasps

    def planner(cloud: Any, *, gripper: GripperSpec, up: np.ndarray, rng: np.random.Generator,
                obstacles: np.ndarray | None = None, **params: Any) -> Grasps:
        extra = {} if obstacles is None else {"obstacles": obstacles}
        arrays = [as_points(cloud), np.zeros((0, 3)) if obstacles is None else obstacles, up]
        key = cache.key(arrays, rng, (method, gripper.name, obstacles is None, sorted(params.items())))
        return cache.run(key, lambda: plan_grasps(cloud, method=method, gripper=gripper, up=up, rng=rng,
                                                  **extra, **params), rng)

    planner.__name__ = method
    return planner


# --------------------------------------------------------------------------- the robot judges
@lru_cache(maxsize=None)
def _tote2base(robot: str) -> np.ndarray:
    from ..robot.arms import robot_workcell

    return np.asarray(robot_workcell(robot).tote2base, dtype=np.float64)


def reach_filter(robot: str) -> Callable[[Grasps, Any], tuple[Grasps, Grasps]] | None:
    """The robot judge ``f(grasps, gripper) -> (kept, rejected)`` of :data:`FUTURE_ROBOTS`; None for ``"none"``.

    Grasps are ``tool2cloud`` poses in the tote frame.  ``"baxter"``: the left arm with the
    thesis's perpendicular mount carrying ``gripper`` (:func:`graspkit.robot.baxter.thesis_mount`),
    each grasp first re-rolled into the wrist's range (``compensate_roll(method="general")``, the
    180-degree twin of a two-finger grasp), then :func:`graspkit.robot.filter_reachable`.
    ``"ur5"``: ``filter_reachable(grasps, robot="ur5")`` in the UR5's work cell, as planned.

    Raises
    ------
    InvalidParameterError
        For a name not in :data:`FUTURE_ROBOTS`.
    """
    from ..errors import InvalidParameterError

    if robot not in FUTURE_ROBOTS:
        raise InvalidParameterError(f"robot must be one of {FUTURE_ROBOTS}, got {robot!r}")
    if robot == "none":
        return None

    def judge(grasps: Grasps, gripper: Any) -> tuple[Grasps, Grasps]:
        from ..robot import compensate_roll, filter_reachable

        c2b = _tote2base(robot)
        if robot == "ur5":
            return filter_reachable(grasps, robot="ur5", cloud2base=c2b)
        from ..robot.baxter import thesis_mount

        spec = get_gripper(gripper)
        mount = thesis_mount("left", gripper=spec.name)
        turned = compensate_roll(grasps, "left", cloud2base=c2b, mount=mount, gripper=spec, method="general")
        return filter_reachable(turned, "left", cloud2base=c2b, mount=mount)

    judge.__name__ = f"reach_{robot}"
    return judge


def _reasons(rejected: Grasps) -> str:
    if not len(rejected) or "reject_reason" not in rejected.meta:
        return "no grasp"
    vals, counts = np.unique(np.asarray(rejected.meta["reject_reason"]).astype(str), return_counts=True)
    return ", ".join(f"{v}: {c}" for v, c in zip(vals, counts))


#: Prefix of the ``reason`` of a clutter pick whose grasps the robot could reach none of.
NOT_REACHABLE_PREFIX = "no reachable grasp"


@dataclass
class ReachPolicy:
    """A tote-emptying policy whose grasps go through a robot judge first (see :func:`reach_filter`).

    Parameters
    ----------
    inner : Policy
        Plans on the frame (e.g. a :class:`~graspkit.experiments.policies.CloudPolicy`).
    robot : str
        One of :data:`FUTURE_ROBOTS`.
    cache : PlanCache
        Shared by the judges of one planner, so each frame is planned once.
    name : str
        Default the inner policy's: the judges then draw the same random streams in ``clear_tote``.
    """

    inner: Any
    robot: str
    cache: PlanCache = field(default_factory=PlanCache)
    name: str = ""

    def __post_init__(self) -> None:
        self.name = self.name or str(getattr(self.inner, "name", type(self.inner).__name__))
        self._judge = reach_filter(self.robot)

    def plan(self, frame: Any, scene: Any, rng: np.random.Generator,
             exclude: Sequence[Any] = ()) -> tuple[Grasps, dict[str, Any]]:
        key = self.cache.key([frame.cloud.points], rng, (self.name, repr(list(exclude))))
        grasps, info = self.cache.run(key, lambda: self.inner.plan(frame, scene, rng, exclude=exclude), rng)
        if self._judge is None or not len(grasps):
            return grasps, dict(info)
        from .policies import gripper_of

        t0 = time.perf_counter()
        kept, rejected = self._judge(grasps, gripper_of(grasps, 0))
        info = {**info, "robot_s": time.perf_counter() - t0}
        if not len(kept):
            return Grasps.empty(f"{NOT_REACHABLE_PREFIX} ({_reasons(rejected)})", method=grasps.method,
                                gripper=grasps.gripper), info
        return kept, info


# --------------------------------------------------------------------------- the two measurements
def _count(values: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for v in values:
        out[v] = out.get(v, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def _call_stats(calls: Sequence[dict[str, Any]]) -> dict[str, Any]:
    t = np.asarray([c["time_s"] for c in calls], dtype=float)
    return {"calls": int(t.size), "plan_median_s": float(np.median(t)) if t.size else float("nan"),
            "plan_mean_s": float(np.mean(t)) if t.size else float("nan"),
            "plan_max_s": float(np.max(t)) if t.size else float("nan"),
            "grasps_per_call": float(np.mean([c["n"] for c in calls])) if calls else float("nan")}


def future_isolated(items: Sequence[str], attempts: int, *, seed: int, oracle: dict[str, Any],
                    noise: Any = None, planners: Sequence[str] = FUTURE_PLANNERS,
                    robots: Sequence[str] = FUTURE_ROBOTS, progress: Callable[[str], None] | None = None
                    ) -> dict[str, Any]:
    """Isolated-item trials of each planner with ``wide``, judged by each robot, the tote as ``obstacles``.

    Parameters
    ----------
    items : sequence of str
        Catalog items.
    attempts : int
        Attempts per item.
    seed : int
        Seeds the scenes, renders, planners and imprecision draws (the same for every judge).
    oracle : dict
        ``{item: {"wide": oracle_item(...)}}`` for the share of the achievable.
    noise : ImprecisionParams, optional
    planners, robots : sequence of str
    progress : callable, optional
        Called with ``"planner/robot"`` when a run is done.

    Returns
    -------
    dict
        ``rows`` (one per planner and judge: success %, share of the achievable, per item,
        failure reasons) and ``calls`` (``{planner: planner calls}``, each made once for all judges).
    """
    from ..evaluate import reasons as R
    from ..evaluate.trials import isolated_trials
    from .oracle import achievable_share

    rows, calls = [], {}
    for pl in planners:
        cache = PlanCache()
        fn = _cached_planner(pl, cache)
        for rob in robots:
            tr = isolated_trials(fn, list(items), _GRIPPER, attempts, rng=seed, robot=reach_filter(rob), noise=noise,
                                 obstacles=True, progress=False)
            recs = tr.records
            n = max(len(recs), 1)
            per = tr.per_item()
            rows.append({"planner": pl, "robot": rob, "attempts": len(recs), "successes": int(sum(r.success for r in recs)),
                         "success": tr.average, "per_item": per, "achievable": achievable_share(per, oracle, _GRIPPER),
                         "not_found": 100.0 * sum(r.reason == R.GRASP_NOT_FOUND for r in recs) / n,
                         "not_reachable": 100.0 * sum(r.reason == R.NOT_REACHABLE for r in recs) / n,
                         "reasons": {k: v for k, v in tr.reason_counts().items() if v},
                         "not_found_details": _count(r.detail[:100] for r in recs if r.reason == R.GRASP_NOT_FOUND),
                         "records": [[r.item, r.attempt, bool(r.success), r.reason] for r in recs]})
            if progress is not None:
                progress(f"{pl}/{rob}")
        calls[pl] = cache.calls
    return {"rows": rows, "calls": calls, "stats": {pl: _call_stats(c) for pl, c in calls.items()}}


def future_clutter(totes: int, n_items: int | tuple[int, int], *, seed: int, noise: Any = None,
                   max_attempts: int | None = None, planners: Sequence[str] = FUTURE_PLANNERS,
                   robots: Sequence[str] = FUTURE_ROBOTS, progress: Callable[[str], None] | None = None
                   ) -> dict[str, Any]:
    """Tote emptying with each planner alone (clutter mode, ``wide``), judged by each robot.

    :func:`~graspkit.experiments.clear_tote.clear_tote` with a :class:`ReachPolicy` around
    ``CloudPolicy("clutter", ("wide",), {"planners": (planner,)})`` (with the harness's
    :data:`~graspkit.experiments.policies.CAUTIOUS` weights after a failure); every judge sees the
    same ``totes`` totes of ``n_items`` items.

    Returns
    -------
    dict
        ``rows`` (the harness's summary per planner and judge, with ``not_reachable``: picks at
        which the robot could reach none of the planned grasps) and ``calls`` per planner.
    """
    from .clear_tote import clear_tote
    from .policies import CAUTIOUS, CloudPolicy

    rows, calls = [], {}
    for pl in planners:
        cache = PlanCache()
        inner = CloudPolicy("clutter", (_GRIPPER,), {"planners": (pl,)}, name=f"{pl}:{_GRIPPER}", cautious=dict(CAUTIOUS))
        for rob in robots:
            res = clear_tote(ReachPolicy(inner, rob, cache), n_items, rounds=totes, rng=seed, imprecision=noise,
                             max_attempts=max_attempts)
            s = res.summary()
            s.update(planner=pl, robot=rob, not_reachable=sum(r.detail.startswith(NOT_REACHABLE_PREFIX)
                                                              for r in res.records),
                     not_found_details=sorted({r.detail[:120] for r in res.records if r.reason == "grasp not found"}))
            rows.append(s)
            if progress is not None:
                progress(f"{pl}/{rob} (clutter)")
        calls[pl] = cache.calls
    return {"rows": rows, "calls": calls, "stats": {pl: _call_stats(c) for pl, c in calls.items()}}


def _wide_oracle(p: Any, items: Sequence[str]) -> dict[str, Any]:
    """The Table 4.1 oracle for ``wide``, seeded as the oracle stage seeds it: ``(seed, item, "wide")``."""
    from .runner import _oracle_task

    return {n: {_GRIPPER: _oracle_task(p, (n, _GRIPPER))} for n in items}


def future_items(p: Any) -> list[str]:
    """The stage's isolated items: ``p.future_items``, else those of ``p.items`` (all) that suit ``wide``.

    In quick mode, only the first of them.
    """
    from ..evaluate.trials import resolve_items

    compatible = resolve_items("compatible", _GRIPPER)
    if p.future_items is not None:
        return list(p.future_items)
    names = compatible if p.items is None else [n for n in p.items if n in compatible]
    return names[:1] if p.quick else names


def run_future(p: Any, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The ``future`` stage of ``graspkit experiments``: AGILE and HAF with ``wide``, isolated and in clutter.

    Parameters
    ----------
    p : ExperimentParams
        Uses ``seed``, ``future_attempts`` (else ``attempts``), ``future_items``, ``future_totes``,
        ``future_tote_items``, ``future_max_picks``, the robot imprecision, and the oracle's size.
    progress : callable, optional
        Called with a label as each run finishes.

    Returns
    -------
    dict
        ``isolated`` and ``clutter`` (see :func:`future_isolated`, :func:`future_clutter`), the
        ``oracle`` for ``wide``, the settings, and ``stage_s`` (seconds per part).
    """
    from ..evaluate.imprecision import ImprecisionParams

    from .runner import planner_available

    noise = ImprecisionParams(position_error_m=p.position_error_m, angle_error_deg=p.angle_error_deg)
    items = future_items(p)
    why = {pl: planner_available(pl, _GRIPPER) for pl in FUTURE_PLANNERS}
    planners = tuple(pl for pl in FUTURE_PLANNERS if not why[pl])
    attempts = int(p.future_attempts or p.attempts)
    tote_items = tuple(p.future_tote_items) if isinstance(p.future_tote_items, (tuple, list)) else int(p.future_tote_items)
    out: dict[str, Any] = {"present": True, "gripper": _GRIPPER, "items": items, "attempts": attempts,
                           "totes": int(p.future_totes), "tote_items": tote_items,
                           "max_picks": p.future_max_picks, "robots": dict(ROBOT_LABELS),
                           "imprecision": [p.position_error_m, p.angle_error_deg], "seed": p.seed, "stage_s": {},
                           "unavailable": {pl: w for pl, w in why.items() if w}}
    t0 = time.perf_counter()
    out["oracle"] = _wide_oracle(p, items) if items else {}
    out["stage_s"]["oracle"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    out["isolated"] = (future_isolated(items, attempts, seed=p.seed, oracle=out["oracle"], noise=noise,
                                       planners=planners, progress=progress) if items else {"rows": [], "calls": {}, "stats": {}})
    out["stage_s"]["isolated"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    out["clutter"] = (future_clutter(int(p.future_totes), tote_items, seed=p.seed, noise=noise,
                                     max_attempts=p.future_max_picks, planners=planners,
                                     progress=progress)
                      if p.future_totes else {"rows": [], "calls": {}, "stats": {}})
    out["stage_s"]["clutter"] = time.perf_counter() - t0
    return out
