"""The ARC'17 stow task in simulation.

:func:`stow_task`: 20 items in a jumble, 15 minutes of robot time.  Every attempt costs the
policy's measured planning time plus a motion time (:class:`MotionModel`); the run counts the
items stowed when the time is up.

References
----------
Thesis section 1.1.3 (stow task: 20 items, 15 minutes), section 3.2 (Baxter).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError, ModelFileError, UnknownMethodError
from .pick_step import PickRecord, draw_items, execute_pick, failure_memory, forget_last, run_rngs, seed_of
from .policies import as_policy, policy_name

__all__ = ["MotionModel", "StowRun", "StowResults", "stow_markdown", "stow_task"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MotionModel:
    """Robot time of one pick attempt, besides planning (s).

    Parameters
    ----------
    success_s : float
        A successful pick-and-place.  20 s: on the thesis's Baxter an attempt is a move to the
        pre-grasp 10 cm above the item, a guarded approach, the grasp, a 10 cm lift, a transfer of
        about 1 m to the storage system, the release and the return.  Baxter's arms were run at
        a fraction of their 1.5 m/s top speed near the tote; about 4 s per large move, 2-3 s per
        guarded approach / lift and 1-2 s to build and check the vacuum seal or close the
        Pincher give 15-20 s.  The ARC'17 stow budget (20 items in 15 minutes = 45 s per item
        for vision, planning, motion and recovery) is consistent with it.
    failure_s : float
        A failed attempt: pre-grasp, approach, grasp, lift, detection of the failure and the move
        back to the camera pose, without the transfer: 12 s.
    perception_s : float
        Capturing and segmenting a frame before planning (0 s: not counted; only the planner's
        measured time is charged).

    References
    ----------
    Thesis section 1.1.3 (stow task), section 3.2 (Baxter); docs/experiments.md.
    """

    success_s: float = 20.0
    failure_s: float = 12.0
    perception_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("success_s", "failure_s", "perception_s"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidParameterError(f"MotionModel.{name} must be finite and >= 0 s, got {v!r}")


# -- the stow task ----------------------------------------------------------------------------
@dataclass
class StowRun:
    """One 15-minute stow run."""

    run: int
    stowed: int
    attempts: int
    robot_time_s: float
    planning_s: float
    end: str
    records: list[PickRecord] = field(default_factory=list)


@dataclass
class StowResults:
    """Results of :func:`stow_task` for one policy."""

    policy: str
    n_items: int
    time_budget_s: float
    motion: MotionModel
    seed: int
    runs: list[StowRun] = field(default_factory=list)
    wall_s: float = 0.0
    skipped: str = ""

    @property
    def mean_stowed(self) -> float:
        return float(np.mean([r.stowed for r in self.runs])) if self.runs else float("nan")

    @property
    def success_rate(self) -> float:
        recs = [x for r in self.runs for x in r.records]
        return 100.0 * sum(x.success for x in recs) / max(len(recs), 1)

    @property
    def planning_s(self) -> float:
        recs = [x for r in self.runs for x in r.records]
        return float(np.mean([x.planner_s for x in recs])) if recs else float("nan")

    def summary(self) -> dict[str, Any]:
        return {"policy": self.policy, "n_items": self.n_items, "time_budget_s": self.time_budget_s,
                "motion": asdict(self.motion), "seed": self.seed, "runs": len(self.runs),
                "stowed": [r.stowed for r in self.runs],
                "mean_stowed": None if not self.runs else round(self.mean_stowed, 2),
                "attempts": [r.attempts for r in self.runs],
                "success_rate": round(self.success_rate, 1),
                "planning_s": None if not self.runs else round(self.planning_s, 3),
                "end": [r.end for r in self.runs], "wall_s": round(self.wall_s, 1), "skipped": self.skipped}

    def to_dict(self) -> dict[str, Any]:
        return {**self.summary(), "records": [[x.to_dict() for x in r.records] for r in self.runs]}

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    def to_markdown(self) -> str:
        return stow_markdown([self])


def stow_markdown(results: Sequence[StowResults]) -> str:
    """One markdown table row per policy: items stowed of n in the time budget."""
    lines = ["| Policy | Runs | Items stowed (mean, per run) | Attempts per run | Pick success % "
             "| Planning s / attempt | Run ends |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        if r.skipped:
            lines.append(f"| {r.policy} | - | - | - | - | - | skipped: {r.skipped} |")
            continue
        s = r.summary()
        ends = ", ".join(f"{e} {s['end'].count(e)}" for e in sorted(set(s["end"])))
        lines.append(f"| {r.policy} | {len(r.runs)} | {r.mean_stowed:.1f} / {r.n_items} "
                     f"({', '.join(map(str, s['stowed']))}) | {np.mean(s['attempts']):.1f} | {r.success_rate:.1f} "
                     f"| {r.planning_s:.2f} | {ends} |")
    return "\n".join(lines) + "\n"


def stow_task(
    policy: Any,
    *,
    n_items: int = 20,
    time_budget_s: float = 900.0,
    motion: MotionModel | None = None,
    runs: int = 1,
    rng: None | int | np.random.Generator = None,
    imprecision: Any = None,
    outcome_params: Any = None,
    pool: str | Sequence[str] = "graspable",
    give_up_after: int = 3,
    camera: Any = None,
) -> StowResults:
    """The ARC'17 stow task in simulation: items stowed from a jumbled tote in a time budget.

    Each attempt renders the tote, plans (its measured time is charged), executes the best grasp
    (``motion.success_s`` or ``motion.failure_s`` is charged) and removes a lifted item.  After a
    failure the robot avoids what failed: a cloud policy drops grasps within 3 cm of the failed
    spot with the same gripper, a Picker policy the strategy that failed on that item (the next
    priority, or the next most visible item).  A run ends when the time is up (an
    attempt whose planning would end after the budget does not count), the tote is empty, or the
    policy finds no grasp ``give_up_after`` times in a row.

    Parameters
    ----------
    policy : str, CloudPolicy, PickerPolicy, Picker or Policy
        As in :func:`clear_tote`.
    n_items : int
        Items in the tote (ARC'17: 20).
    time_budget_s : float
        Robot time (ARC'17: 15 minutes = 900 s).
    motion : MotionModel, optional
        Motion time per attempt (default 20 s per pick-and-place, 12 s per failed attempt).
    runs : int
        Independent totes.
    rng : None, int or Generator
        Seed; run ``k``'s tote depends only on (seed, k).
    imprecision, outcome_params, pool, camera
        As in :func:`clear_tote`.
    give_up_after : int
        Consecutive "no grasp" results after which the run stops.

    Returns
    -------
    StowResults

    References
    ----------
    Thesis section 1.1.3 (20 items in an unstructured jumble, 15 minutes), Table 4.7.
    """
    from ..scene import make_scene, render

    if not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InvalidParameterError(f"runs must be a positive integer, got {runs!r}")
    if not np.isfinite(time_budget_s) or time_budget_s <= 0:
        raise InvalidParameterError(f"time_budget_s must be > 0 s, got {time_budget_s!r}")
    motion = motion or MotionModel()
    pol = as_policy(policy)
    name = policy_name(pol)
    seed = seed_of(rng)
    res = StowResults(policy=name, n_items=int(n_items), time_budget_s=float(time_budget_s), motion=motion, seed=seed)
    t_start = time.perf_counter()
    for k in range(int(runs)):
        scene_rng, g = run_rngs(seed, 1000 + k, name)
        scene = make_scene(draw_items(int(n_items), scene_rng, pool), rng=scene_rng, clutter=True)
        clock, stowed, none_row, a = 0.0, 0, 0, 0
        exclude: list[Any] = []
        run = StowRun(run=k, stowed=0, attempts=0, robot_time_s=0.0, planning_s=0.0, end="time up")
        while True:
            if not scene.items:
                run.end = "empty"
                break
            frame = render(scene, camera, rng=g)
            try:
                grasps, info = pol.plan(frame, scene, g, exclude=exclude)
            except (ModelFileError, UnknownMethodError) as exc:
                res.skipped = str(exc)
                res.wall_s = time.perf_counter() - t_start
                return res
            clock += motion.perception_s + info["planner_s"]
            run.planning_s += info["planner_s"]
            if clock > time_budget_s:
                clock = time_budget_s
                break
            if not len(grasps):
                none_row += 1
                exclude = []
                if none_row >= give_up_after:
                    run.end = "no grasp"
                    break
                continue
            none_row = 0
            ok, idx, reason, detail, gripper = execute_pick(scene, frame, grasps, rng=g, imprecision=imprecision,
                                                            params=outcome_params)
            cost = motion.success_s if ok else motion.failure_s
            if clock + cost > time_budget_s:  # the motion would not finish in time: not counted
                clock = time_budget_s
                break
            clock += cost
            src = grasps.meta.get("source")
            run.records.append(PickRecord(k, a, len(scene.items), ok, reason, detail,
                                          scene.items[idx].name if idx is not None else "", gripper,
                                          str(src[0]) if src is not None else grasps.method, info["planner_s"]))
            a += 1
            if ok:
                scene = scene.remove(idx)
                stowed += 1
                forget_last(exclude)
            else:
                forget_last(exclude)
                exclude.append(failure_memory(grasps, info, gripper))
                exclude = exclude[-10:]
        run.stowed, run.attempts, run.robot_time_s = stowed, len(run.records), clock
        res.runs.append(run)
        log.info("%s stow run %d: %d/%d stowed in %.0f s (%s)", name, k, stowed, n_items, clock, run.end)
    res.wall_s = time.perf_counter() - t_start
    return res
