"""Behaviour pins: planners on the bundled real clouds and a seeded quick experiments run, exactly."""

from __future__ import annotations

import json


from golden.golden import EXPERIMENTS_JSON, PLANNERS_JSON, experiments_output, planner_outputs


def _diff(expected: dict, actual: dict) -> list[str]:
    keys = sorted(set(expected) | set(actual))
    return [k for k in keys if expected.get(k) != actual.get(k)]


def test_planner_outputs_match_golden():
    expected = json.loads(PLANNERS_JSON.read_text())
    actual = planner_outputs()
    changed = _diff(expected, actual)
    assert not changed, f"{len(changed)} planner outputs changed, e.g. {changed[:5]}"


def test_quick_experiments_match_golden():
    expected = json.loads(EXPERIMENTS_JSON.read_text())
    actual = experiments_output()
    changed = _diff(expected, actual)
    assert not changed, f"experiment sections changed: {changed}"
