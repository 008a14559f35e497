"""The ARC'17 stow task: the time budget, the motion model, bad arguments."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.experiments.clear_tote import clear_tote
from graspkit.experiments.pick_step import draw_items
from graspkit.experiments.stow import MotionModel, stow_markdown, stow_task


def test_stow_task_respects_the_time_budget() -> None:
    motion = MotionModel(success_s=20.0, failure_s=12.0)
    res = stow_task("clutter", n_items=3, time_budget_s=45.0, motion=motion, runs=1, rng=0)
    run = res.runs[0]
    assert run.robot_time_s <= 45.0 + 1e-9
    assert run.stowed == sum(r.success for r in run.records) <= 3
    # each counted attempt cost at least its motion time: at most 45 / 12 = 3 attempts
    assert run.attempts <= 3
    charged = sum(motion.success_s if r.success else motion.failure_s for r in run.records)
    assert charged + sum(r.planner_s for r in run.records) <= 45.0 + 1e-6
    md = stow_markdown([res])
    assert "clutter:vacuum" in md and "/ 3" in md


def test_bad_arguments_raise() -> None:
    with pytest.raises(InvalidParameterError, match="success_s"):
        MotionModel(success_s=-1.0)
    with pytest.raises(InvalidParameterError, match="rounds"):
        clear_tote("clutter", 3, rounds=0)
    with pytest.raises(InvalidParameterError, match="n_items"):
        draw_items(100, np.random.default_rng(0))
    with pytest.raises(InvalidParameterError, match="time_budget_s"):
        stow_task("clutter", n_items=3, time_budget_s=0.0)
