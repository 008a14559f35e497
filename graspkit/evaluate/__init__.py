"""Simulated grasp-and-lift: the outcome model, isolated-item trials, reports.

The thesis judged every planner on a real Baxter (10 attempts per item, success % and failure
reasons; chapter 4).  This package does the same in simulation:

* :func:`grasp_outcome` / :func:`evaluate_poses`: does a vacuum or two-finger grasp lift the item,
  and if not, which of the thesis's failure reasons applies (:mod:`.reasons`);
* :func:`isolated_trials`: the thesis protocol on rendered scenes with robot imprecision;
* :mod:`.reports`: markdown, JSON and figures in the style of thesis Figures 4.4-4.8;

Names load lazily, so importing this package (e.g. for the CLI) stays light.

References
----------
Thesis chapter 4 and section 5.3.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "Outcome", "OutcomeBatch", "OutcomeParams", "evaluate_poses", "grasp_outcome",
    "World", "make_world", "REASONS",
    "ImprecisionParams", "perturb_poses", "isolated_trials", "TrialResults", "AttemptRecord",
    "write_report", "results_markdown", "load_results",
]

_LAZY = {
    "Outcome": ".outcome", "OutcomeBatch": ".outcome", "OutcomeParams": ".params",
    "evaluate_poses": ".outcome", "grasp_outcome": ".outcome",
    "World": ".world", "make_world": ".world", "REASONS": ".reasons",
    "ImprecisionParams": ".imprecision", "perturb_poses": ".imprecision", "isolated_trials": ".trials",
    "TrialResults": ".trials", "AttemptRecord": ".trials",
    "write_report": ".reports", "results_markdown": ".reports", "load_results": ".reports",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'graspkit.evaluate' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
