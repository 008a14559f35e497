"""The clutter and stow experiments together, as markdown and JSON."""

from __future__ import annotations

import json

from graspkit.experiments.policies import CloudPolicy


def test_report_of_both_experiments_is_markdown_and_json() -> None:
    from graspkit.experiments.clutter_stow import run_clutter_stow

    rep = run_clutter_stow(policies=[CloudPolicy("clutter", "vacuum")], clutter_items=2, clutter_rounds=1,
                           stow_items=2, stow_runs=1, time_budget_s=30.0, seed=1)
    md = rep.to_markdown()
    assert "### Tote emptying" in md and "### Stow task" in md and md.count("clutter:vacuum") == 2
    doc = json.loads(rep.to_json())
    assert doc["settings"]["time_budget_s"] == 30.0
    assert doc["stow"][0]["stowed"][0] <= 2
