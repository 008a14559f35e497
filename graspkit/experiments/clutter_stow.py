"""The clutter and stow experiments as the experiments runner includes them.

:func:`run_clutter_stow` runs :func:`~graspkit.experiments.clear_tote.clear_tote` and
:func:`~graspkit.experiments.stow.stow_task` for every policy of
:func:`~graspkit.experiments.policies.default_policies` and gathers the tables.

References
----------
Thesis sections 1.1.3 and 6.2; Breyer et al., CoRL 2020.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from typing import Any, Sequence

from .clear_tote import ClutterResults, clear_tote, clutter_markdown, dense_clutter
from .policies import default_policies, policy_name
from .stow import MotionModel, StowResults, stow_markdown, stow_task

__all__ = ["ClutterStowReport", "run_clutter_stow", "clutter_and_stow"]


# -- the experiments the runner includes ------------------------------------------------------
@dataclass
class ClutterStowReport:
    """Clutter-removal and stow-task results of several policies, with the settings used."""

    clutter: list[ClutterResults]
    stow: list[StowResults]
    settings: dict[str, Any]
    wall_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"settings": self.settings, "wall_s": round(self.wall_s, 1),
                "clutter": [r.to_dict() for r in self.clutter], "stow": [r.to_dict() for r in self.stow]}

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    def to_markdown(self) -> str:
        s = self.settings
        parts = [
            f"### Tote emptying (VGN clutter-removal protocol)\n\n{s['clutter_rounds']} rounds x "
            f"{s['clutter_items']} items per policy, seed {s['seed']}, 1 cm / 1 deg robot imprecision, "
            f"failure memory {'on' if s['memory'] else 'off'}.\n\n" + clutter_markdown(self.clutter),
            f"### Stow task (ARC'17)\n\n{s['stow_runs']} run(s) x {s['stow_items']} items, "
            f"{s['time_budget_s']:.0f} s of robot time, motion {s['motion']['success_s']:.0f} s per pick-and-place "
            f"and {s['motion']['failure_s']:.0f} s per failed attempt plus the measured planning time, "
            f"seed {s['seed']}.\n\n" + stow_markdown(self.stow),
            f"Wall time: {self.wall_s:.0f} s.\n",
        ]
        return "\n".join(parts)


def run_clutter_stow(
    *,
    quick: bool = False,
    seed: int = 0,
    policies: Sequence[Any] | None = None,
    clutter_items: int | None = None,
    clutter_rounds: int | None = None,
    stow_items: int | None = None,
    stow_runs: int | None = None,
    time_budget_s: float = 900.0,
    motion: MotionModel | None = None,
    memory: bool = True,
    progress: Any = None,
) -> ClutterStowReport:
    """Both experiments for every policy of :func:`default_policies` (or ``policies``).

    Parameters
    ----------
    quick : bool
        CI mode: 3 items x 1 round of tote emptying, one stow run of 4 items in 120 s.
    seed : int
        Same seed, same totes for every policy.
    policies : list, optional
        Default :func:`default_policies`.
    clutter_items, clutter_rounds, stow_items, stow_runs : int, optional
        Defaults 5 x 10 and 20 x 2 (quick: 3 x 1 and 4 x 1).
    time_budget_s : float
        Stow-task robot time (900 s; quick: 120 s).
    motion : MotionModel, optional
    memory : bool
        As in :func:`clear_tote`.
    progress : callable, optional
        ``progress(message)`` after each policy (e.g. a progress bar's update).

    Returns
    -------
    ClutterStowReport
    """
    t0 = time.perf_counter()
    pols = list(policies) if policies is not None else default_policies()
    ci = clutter_items or (3 if quick else 5)
    cr = clutter_rounds or (1 if quick else 10)
    si = stow_items or (4 if quick else 20)
    sr = stow_runs or (1 if quick else 2)
    budget = 120.0 if quick and time_budget_s == 900.0 else float(time_budget_s)
    motion = motion or MotionModel()
    clutter, stow = [], []
    for p in pols:
        clutter.append(clear_tote(p, ci, rounds=cr, rng=seed, memory=memory))
        if progress is not None:
            progress(f"clutter {policy_name(p)}")
    for p in pols:
        stow.append(stow_task(p, n_items=si, time_budget_s=budget, motion=motion, runs=sr, rng=seed))
        if progress is not None:
            progress(f"stow {policy_name(p)}")
    settings = {"seed": int(seed), "quick": bool(quick), "clutter_items": ci, "clutter_rounds": cr,
                "stow_items": si, "stow_runs": sr, "time_budget_s": budget, "motion": asdict(motion),
                "memory": bool(memory), "pool": "graspable", "imprecision": {"position_error_m": 0.01,
                                                                              "angle_error_deg": 1.0}}
    return ClutterStowReport(clutter, stow, settings, time.perf_counter() - t0)


def clutter_and_stow(p: Any, bar: Any = None) -> dict[str, Any]:
    """The clutter and stow sections of an experiments run.

    Tote clearing (:func:`~graspkit.experiments.clear_tote.clear_tote`) and the stow task
    (:func:`~graspkit.experiments.stow.stow_task`) for every policy of :func:`default_policies`, and
    the dense-clutter comparison (:func:`~graspkit.experiments.clear_tote.dense_clutter`).

    Parameters
    ----------
    p : ExperimentParams
        Uses ``clutter_items``, ``clutter_rounds``, ``stow_runs`` and ``seed``.
    bar : tqdm progress bar, optional
        Advanced by one per policy and protocol.
    """
    policies = default_policies()
    out: dict[str, Any] = {}
    t0 = time.perf_counter()
    cl = []
    for pol in policies:
        if bar is not None:
            bar.set_postfix_str(f"clutter: {getattr(pol, 'name', pol)}")
        cl.append(clear_tote(pol, p.clutter_items, rounds=p.clutter_rounds, rng=p.seed))
        if bar is not None:
            bar.update(1)
    out["clutter"] = {"present": True, "function": "graspkit.experiments.clear_tote.clear_tote",
                      "doc": f"VGN's clutter-removal protocol: {p.clutter_rounds} totes of {p.clutter_items} items "
                             "per policy, a round ends when the tote is empty, no grasp is found or three attempts "
                             "fail in a row",
                      "markdown": clutter_markdown(cl), "result": [c.summary() for c in cl],
                      "wall_s": time.perf_counter() - t0}
    out["dense"] = dense_clutter(p.clutter_rounds, rng=p.seed,
                                 progress=None if bar is None else (lambda name: bar.update(1)))
    t0 = time.perf_counter()
    st = []
    for pol in policies:
        if bar is not None:
            bar.set_postfix_str(f"stow: {getattr(pol, 'name', pol)}")
        st.append(stow_task(pol, runs=p.stow_runs, rng=p.seed))
        if bar is not None:
            bar.update(1)
    out["stow"] = {"present": True, "function": "graspkit.experiments.stow.stow_task",
                   "doc": f"ARC'17 stow task: {p.stow_runs} run(s) of 20 jumbled items, 15 minutes of robot time "
                          "(measured planning time + the module's motion model)",
                   "markdown": stow_markdown(st), "result": [r.summary() for r in st],
                   "wall_s": time.perf_counter() - t0}
    return out
