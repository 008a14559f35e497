"""Tote emptying (VGN protocol) and the stow task on small rendered totes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.evaluate import ImprecisionParams
from graspkit.scene import make_scene, render
from graspkit.strategy import Picker
from graspkit.experiments.clear_tote import clear_tote, clutter_markdown
from graspkit.experiments.pick_step import draw_items, touched_item
from graspkit.experiments.policies import CloudPolicy, PickerPolicy
from graspkit.experiments.stow import MotionModel, stow_markdown, stow_task


def test_touched_item_finds_the_item_under_a_top_down_pose() -> None:
    scene = make_scene(["expo_eraser", "composition_book", "crayons"], rng=1, clutter=True)
    frame = render(scene, rng=1)
    for j, it in enumerate(scene.items):
        top = it.mesh.bounds[1, 2]
        xy = it.mesh.bounds.mean(axis=0)[:2]
        # only test items whose centre column is not covered by another item
        pose = np.diag([1.0, -1.0, -1.0, 1.0])
        pose[:3, 3] = (xy[0], xy[1], top)
        got = touched_item(scene, frame, pose)
        covered = any(o.mesh.bounds[0, 2] > top - 1e-3 and np.all(np.abs(o.mesh.bounds.mean(0)[:2] - xy) < 0.05)
                      for k, o in enumerate(scene.items) if k != j)
        if not covered:
            assert got == j


def test_clear_tote_protocol_is_consistent() -> None:
    res = clear_tote("clutter", 3, rounds=1, rng=0)
    assert res.policy == "clutter:vacuum"
    assert 1 <= res.attempts <= 2 * 3 + 2
    assert len(res.cleared) == 1 and 0 <= res.cleared[0] <= 3
    assert sum(r.success for r in res.records) == res.cleared[0]
    assert res.round_end[0] in ("empty", "no grasp", "two failures", "attempt limit")
    if res.round_end[0] == "empty":
        assert res.cleared[0] == 3
    if res.round_end[0] == "two failures":
        assert not res.records[-1].success and not res.records[-2].success
    # a success is never followed by the same item again
    done = [r.item for r in res.records if r.success]
    assert len(done) == len(set(done))
    assert 0.0 <= res.percent_cleared <= 100.0
    assert res.percent_cleared == pytest.approx(100.0 * res.cleared[0] / 3)
    doc = json.loads(res.to_json())
    assert doc["attempts"] == res.attempts and len(doc["records"]) == res.attempts
    md = res.to_markdown()
    assert "clutter:vacuum" in md and md.count("\n") == 3


def test_same_seed_same_totes_and_outcomes() -> None:
    pool = ["expo_eraser", "crayons", "composition_book", "windex"]
    a = clear_tote(CloudPolicy("clutter", "vacuum"), 2, rounds=1, rng=5, imprecision=ImprecisionParams(0.0, 0.0),
                   pool=pool)
    b = clear_tote(CloudPolicy("clutter", "vacuum"), 2, rounds=1, rng=5, imprecision=ImprecisionParams(0.0, 0.0),
                   pool=pool)
    assert a.records and set(r.item for r in a.records) <= set(pool) | {""}
    assert [(r.item, r.success) for r in a.records] == [(r.item, r.success) for r in b.records]


def test_picker_policy_on_the_most_visible_segment() -> None:
    res = clear_tote(PickerPolicy(Picker(rng=0), name="thesis"), 3, rounds=1, rng=2)
    assert res.policy == "thesis" and res.attempts >= 1
    assert all(r.gripper in ("vacuum", "pincher", "") for r in res.records)


def test_missing_model_is_reported_as_skipped() -> None:
    res = clear_tote(CloudPolicy("no_such_planner", "pincher"), 3, rounds=1, rng=0)
    assert res.skipped and res.attempts == 0
    assert "skipped" in clutter_markdown([res])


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


def test_draw_items_excludes_table_4_6_items() -> None:
    names = draw_items(33, np.random.default_rng(0))
    assert len(set(names)) == 33
    assert "epsom_salts" not in names and "mesh_cup" not in names


def test_report_of_both_experiments_is_markdown_and_json() -> None:
    from graspkit.experiments.clutter_stow import run_clutter_stow

    rep = run_clutter_stow(policies=[CloudPolicy("clutter", "vacuum")], clutter_items=2, clutter_rounds=1,
                           stow_items=2, stow_runs=1, time_budget_s=30.0, seed=1)
    md = rep.to_markdown()
    assert "### Tote emptying" in md and "### Stow task" in md and md.count("clutter:vacuum") == 2
    doc = json.loads(rep.to_json())
    assert doc["settings"]["time_budget_s"] == 30.0
    assert doc["stow"][0]["stowed"][0] <= 2
