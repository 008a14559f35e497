"""Tote emptying: VGN's clutter-removal protocol in simulation.

:func:`clear_tote` drops ``n_items`` items into the tote per round and repeats the pick step
(:func:`graspkit.experiments.pick_step.execute_pick`) until the tote is empty, no grasp is found,
or ``max_failures`` attempts fail in a row (3).  ``n_items`` may be a range ``(6, 10)``: each tote
draws its own count.  It reports the pick success rate, the % of items cleared, the failure
reasons and the planning time per pick.

References
----------
Breyer et al., "Volumetric Grasping Network", CoRL 2020 (clutter-removal protocol); thesis section 6.2.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError, ModelFileError, UnknownMethodError
from .pick_step import PickRecord, draw_items, execute_pick, failure_memory, forget_last, run_rngs, seed_of
from .policies import as_policy, policy_name

__all__ = ["ClutterResults", "clutter_markdown", "clear_tote", "dense_clutter", "DENSE_ITEMS"]

#: Items per tote of the dense-clutter comparison: each tote draws 6 to 10.
DENSE_ITEMS = (6, 10)

log = logging.getLogger(__name__)


# -- tote emptying ----------------------------------------------------------------------------
@dataclass
class ClutterResults:
    """Results of :func:`clear_tote` for one policy.

    Attributes
    ----------
    policy : str
    n_items : int or (int, int)
        Items per tote, or the range each tote's count is drawn from.
    rounds, seed : int
    records : list of PickRecord
    cleared : list of int
        Items removed per round.
    items : list of int
        Items dropped per round.
    round_end : list of str
        Why each round ended (``"empty"``, ``"no grasp"``, ``"3 failures"``, ``"attempt limit"``).
    wall_s : float
    skipped : str
        Non-empty when the policy could not run at all (e.g. a model file is missing).
    """

    policy: str
    n_items: Any
    rounds: int
    seed: int
    records: list[PickRecord] = field(default_factory=list)
    cleared: list[int] = field(default_factory=list)
    items: list[int] = field(default_factory=list)
    round_end: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    skipped: str = ""

    @property
    def attempts(self) -> int:
        return len(self.records)

    @property
    def success_rate(self) -> float:
        """Picks that lifted their item, % of attempts."""
        return 100.0 * sum(r.success for r in self.records) / max(len(self.records), 1)

    @property
    def percent_cleared(self) -> float:
        """Items removed, % of the items dropped into the totes."""
        total = sum(self.items) if self.items else self.n_items * len(self.cleared)
        return 100.0 * sum(self.cleared) / max(total, 1)

    @property
    def planning_s(self) -> float:
        """Mean planning time per attempt (s)."""
        return float(np.mean([r.planner_s for r in self.records])) if self.records else float("nan")

    def reason_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.records:
            if not r.success:
                out[r.reason] = out.get(r.reason, 0) + 1
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))

    def gripper_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.records:
            if r.gripper:
                out[r.gripper] = out.get(r.gripper, 0) + 1
        return out

    def summary(self) -> dict[str, Any]:
        n = list(self.n_items) if isinstance(self.n_items, tuple) else self.n_items
        return {"policy": self.policy, "n_items": n, "rounds": len(self.cleared), "seed": self.seed,
                "items": int(sum(self.items)), "cleared_items": int(sum(self.cleared)),
                "attempts": self.attempts, "success_rate": round(self.success_rate, 1),
                "percent_cleared": round(self.percent_cleared, 1),
                "planning_s": None if not self.records else round(self.planning_s, 3),
                "round_end": {k: self.round_end.count(k) for k in sorted(set(self.round_end))},
                "failures": self.reason_counts(), "grippers": self.gripper_counts(),
                "wall_s": round(self.wall_s, 1), "skipped": self.skipped}

    def to_dict(self) -> dict[str, Any]:
        return {**self.summary(), "cleared": list(self.cleared), "items_list": list(self.items), "round_end_list": list(self.round_end),
                "records": [r.to_dict() for r in self.records]}

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    def to_markdown(self) -> str:
        return clutter_markdown([self])


def clutter_markdown(results: Sequence[ClutterResults]) -> str:
    """One markdown table row per policy: success rate, % cleared, planning time, round ends."""
    lines = ["| Policy | Rounds x items | Attempts | Pick success % | Items cleared % | Planning s / pick "
             "| Round ends | Main failures |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.skipped:
            lines.append(f"| {r.policy} | - | - | - | - | - | skipped: {r.skipped} | - |")
            continue
        s = r.summary()
        ends = ", ".join(f"{k} {v}" for k, v in s["round_end"].items())
        fails = ", ".join(f"{k} {v}" for k, v in list(s["failures"].items())[:3]) or "-"
        n = f"{r.n_items[0]}-{r.n_items[1]}" if isinstance(r.n_items, tuple) else r.n_items
        lines.append(f"| {r.policy} | {len(r.cleared)} x {n} | {r.attempts} | {r.success_rate:.1f} "
                     f"| {r.percent_cleared:.1f} | {r.planning_s:.2f} | {ends} | {fails} |")
    return "\n".join(lines) + "\n"


def clear_tote(
    planner_or_picker: Any,
    n_items: int | tuple[int, int] = 5,
    *,
    rounds: int = 10,
    rng: None | int | np.random.Generator = None,
    imprecision: Any = None,
    outcome_params: Any = None,
    pool: str | Sequence[str] = "graspable",
    max_attempts: int | None = None,
    camera: Any = None,
    memory: bool = True,
    max_failures: int = 3,
) -> ClutterResults:
    """VGN's clutter-removal protocol with a policy on rendered totes.

    Parameters
    ----------
    planner_or_picker : str, CloudPolicy, PickerPolicy, Picker or Policy
        A method name (``"clutter"``, ``"haf"``...; planned on the whole cloud), a policy object, or a
        :class:`~graspkit.strategy.Picker` (thesis pipeline on the most visible item's segment).
    n_items : int or (int, int)
        Items dropped into the tote per round, or an inclusive range each round draws from
        (from the round's scene stream, so every policy sees the same totes).
    rounds : int
        Number of totes.
    rng : None, int or Generator
        Seed; round ``k``'s tote depends only on (seed, k), so every policy sees the same totes.
    imprecision : graspkit.evaluate.ImprecisionParams, optional
        Robot imprecision (default 1 cm, 1 deg).
    outcome_params : graspkit.evaluate.OutcomeParams, optional
    pool : "graspable", "all" or list of str
        Items to draw from (default: the 33 the thesis gives a strategy, Table 4.6 excluded).
    max_attempts : int, optional
        Safety cap per round (default ``2 * n_items + 2``).
    camera : graspkit.scene.Camera, optional
    memory : bool
        The robot remembers its last 10 failed attempts of the round (spot and gripper; for a
        Picker the item and the strategy that failed), so it does not repeat them and tries
        something else, as the thesis's second priority does.  False = memoryless (the planner may repeat a failed grasp).
    max_failures : int
        A round ends after this many failed attempts in a row (3).

    Returns
    -------
    ClutterResults
        ``success_rate``, ``percent_cleared``, ``planning_s``, per-attempt ``records``.

    References
    ----------
    Breyer et al., CoRL 2020 (a round ends when the tote is empty, no grasp is found or attempts
    fail in a row); thesis section 6.2.
    """
    from ..scene import make_scene, render

    if not isinstance(rounds, (int, np.integer)) or rounds < 1:
        raise InvalidParameterError(f"rounds must be a positive integer, got {rounds!r}")
    if isinstance(n_items, (tuple, list)):
        if (len(n_items) != 2 or not all(isinstance(v, (int, np.integer)) for v in n_items)
                or not 1 <= n_items[0] <= n_items[1]):
            raise InvalidParameterError(f"n_items must be a positive integer or a range (lo, hi) with 1 <= lo <= hi, "
                                        f"got {n_items!r}")
        n_items = (int(n_items[0]), int(n_items[1]))
    elif not isinstance(n_items, (int, np.integer)) or n_items < 1:
        raise InvalidParameterError(f"n_items must be a positive integer, got {n_items!r}")
    if not isinstance(max_failures, (int, np.integer)) or max_failures < 1:
        raise InvalidParameterError(f"max_failures must be a positive integer, got {max_failures!r}")
    policy = as_policy(planner_or_picker)
    name = policy_name(policy)
    seed = seed_of(rng)
    res = ClutterResults(policy=name, n_items=n_items if isinstance(n_items, tuple) else int(n_items),
                         rounds=int(rounds), seed=seed)
    t_start = time.perf_counter()
    for k in range(int(rounds)):
        scene_rng, g = run_rngs(seed, k, name)
        n = int(scene_rng.integers(n_items[0], n_items[1] + 1)) if isinstance(n_items, tuple) else int(n_items)
        cap = int(max_attempts) if max_attempts is not None else 2 * n + 2
        scene = make_scene(draw_items(n, scene_rng, pool), rng=scene_rng, clutter=True)
        removed, fails, end = 0, 0, "attempt limit"
        exclude: list[Any] = []
        for a in range(cap):
            if not scene.items:
                end = "empty"
                break
            frame = render(scene, camera, rng=g)
            try:
                grasps, info = policy.plan(frame, scene, g, exclude=exclude)
            except (ModelFileError, UnknownMethodError) as exc:
                res.skipped = str(exc)
                res.wall_s = time.perf_counter() - t_start
                return res
            if not len(grasps):
                res.records.append(PickRecord(k, a, len(scene.items), False, "grasp not found",
                                              str(grasps.reason), "", "", "", info["planner_s"]))
                end = "no grasp"
                break
            t0 = time.perf_counter()
            ok, idx, reason, detail, gripper = execute_pick(scene, frame, grasps, rng=g, imprecision=imprecision,
                                                            params=outcome_params)
            src = grasps.meta.get("source")
            res.records.append(PickRecord(k, a, len(scene.items), ok, reason, detail,
                                          scene.items[idx].name if idx is not None else "", gripper,
                                          str(src[0]) if src is not None else grasps.method, info["planner_s"],
                                          time.perf_counter() - t0))
            if ok:
                scene = scene.remove(idx)
                removed += 1
                fails = 0
                forget_last(exclude)
            else:
                fails += 1
                if memory:
                    forget_last(exclude)
                    exclude.append(failure_memory(grasps, info, gripper))
                    exclude = exclude[-10:]
                if fails >= max_failures:
                    end = f"{max_failures} failures"
                    break
        else:
            if not scene.items:
                end = "empty"
        if not scene.items:
            end = "empty"
        res.cleared.append(removed)
        res.items.append(n)
        res.round_end.append(end)
        log.info("%s round %d: %d/%d cleared (%s)", name, k, removed, n, end)
    res.wall_s = time.perf_counter() - t_start
    return res


def dense_clutter(rounds: int = 10, *, rng: None | int | np.random.Generator = 0, policies: Sequence[Any] | None = None,
                  progress: Any = None) -> dict[str, Any]:
    """The dense-clutter comparison of the experiments' clutter stage.

    :func:`clear_tote` with every policy of :func:`~graspkit.experiments.policies.clutter_policies`
    on the same ``rounds`` totes of :data:`DENSE_ITEMS` items (stacked and touching: the scene's
    clutter drop), until a tote is empty or 3 attempts fail in a row.

    Parameters
    ----------
    rounds : int
        Totes per policy.
    rng : None, int or Generator
        Seed of the totes.
    policies : sequence, optional
        Default :func:`~graspkit.experiments.policies.clutter_policies`.
    progress : callable, optional
        Called with each policy's name when it is done.

    Returns
    -------
    dict
        ``markdown`` (the table), ``result`` (each policy's summary), ``doc`` and ``wall_s``.
    """
    from .policies import clutter_policies

    t0 = time.perf_counter()
    out = []
    for pol in (clutter_policies() if policies is None else policies):
        out.append(clear_tote(pol, DENSE_ITEMS, rounds=rounds, rng=rng))
        if progress is not None:
            progress(policy_name(pol))
    return {"present": True, "function": "graspkit.experiments.clear_tote.dense_clutter",
            "doc": f"{rounds} totes of {DENSE_ITEMS[0]}-{DENSE_ITEMS[1]} stacked items per policy, clutter mode on the "
                   "whole frame, until the tote is empty or 3 attempts fail in a row",
            "markdown": clutter_markdown(out), "result": [r.summary() for r in out],
            "wall_s": time.perf_counter() - t0}
