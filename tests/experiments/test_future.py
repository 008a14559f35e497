"""The ``future`` stage: AGILE vs HAF with ``wide``, judged with Baxter and the UR5 (small, seeded runs)."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.experiments.future import (
    FUTURE_ROBOTS,
    NOT_REACHABLE_PREFIX,
    PlanCache,
    ReachPolicy,
    future_clutter,
    future_isolated,
    reach_filter,
)
from graspkit.experiments.future_report import future_goal_line, future_tables, write_future
from graspkit.experiments.runner import ExperimentParams, ExperimentResults, merge_results
from graspkit.grasp import Grasps
from graspkit.transforms import pose_from_rt


def _top_down(xy, z=0.05, roll=0.0):
    c, s = np.cos(roll), np.sin(roll)
    R = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # approach (z) straight down
    return pose_from_rt(R, np.array([xy[0], xy[1], z]))


def test_plan_cache_replays_the_result_and_the_random_stream():
    cache = PlanCache()
    pts = np.arange(12.0).reshape(4, 3)
    draws = []

    def plan(g):
        g.normal(size=5)  # the planner consumes its stream
        return Grasps.empty("nothing")

    for _ in range(2):
        g = np.random.default_rng(7)
        out = cache.run(cache.key([pts], g, "x"), lambda: plan(g), g)
        draws.append(g.normal(size=3))  # what the harness draws after the plan
        assert not len(out) and out.reason == "nothing"
    assert len(cache.calls) == 1 and cache.calls[0]["reason"] == "nothing"
    np.testing.assert_array_equal(draws[0], draws[1])
    g = np.random.default_rng(8)  # another stream state is another input
    assert cache.key([pts], g, "x") != cache.key([pts], np.random.default_rng(7), "x")
    assert cache.key([pts + 1e-9], np.random.default_rng(7), "x") != cache.key([pts], np.random.default_rng(7), "x")


def test_reach_filter_judges_top_down_tote_grasps_on_both_robots():
    with pytest.raises(InvalidParameterError, match="ur10"):
        reach_filter("ur10")
    assert reach_filter("none") is None
    poses = np.stack([_top_down((0.0, 0.0), roll=np.radians(150.0)), _top_down((0.0, 0.0), z=3.0)])
    g = Grasps(poses, np.array([1.0, 0.5]), np.full(2, 0.05), gripper="wide", method="test")
    for robot in ("baxter", "ur5"):
        kept, rejected = reach_filter(robot)(g, "wide")
        assert list(kept.meta["source_index"]) == [0], robot  # the tote centre, 5 cm up: reachable
        assert list(rejected.meta["source_index"]) == [1]  # 3 m above the tote: not
        assert rejected.meta["reject_reason"][0] == "out_of_workspace"


def test_isolated_trials_plan_once_for_every_judge():
    oracle = {"duct_tape": {"wide": {"liftable": True, "placements_ok": 1, "placements": 1}}}
    out = future_isolated(["duct_tape"], 1, seed=0, oracle=oracle, planners=("haf",), robots=("none", "ur5"))
    assert len(out["calls"]["haf"]) == 1  # one planner call, replayed for the second judge
    rows = out["rows"]
    assert [(r["planner"], r["robot"]) for r in rows] == [("haf", "none"), ("haf", "ur5")]
    for r in rows:
        assert r["attempts"] == 1 and r["successes"] == int(r["records"][0][2])
        assert r["achievable"]["items"] == 1 and r["achievable"]["share"] == pytest.approx(r["success"])
        assert r["not_reachable"] == (100.0 if r["records"][0][3] == "grasp not reachable" else 0.0)
    assert rows[0]["not_reachable"] == 0.0  # no arm, nothing is unreachable
    assert out["stats"]["haf"]["calls"] == 1 and out["stats"]["haf"]["plan_median_s"] > 0


def test_clutter_run_shares_the_first_plan_across_judges():
    out = future_clutter(1, 2, seed=1, max_attempts=1, planners=("haf",), robots=("none", "baxter"))
    assert len(out["calls"]["haf"]) == 1  # same tote, same stream: the first frame is planned once
    rows = out["rows"]
    assert [r["robot"] for r in rows] == ["none", "baxter"]
    for r in rows:
        assert r["rounds"] == 1 and r["items"] == 2 and r["attempts"] == 1
        assert 0 <= r["cleared_items"] <= 1 and r["not_reachable"] in (0, 1)
    assert rows[0]["not_reachable"] == 0


def test_reach_policy_turns_unreachable_grasps_into_no_grasp():
    class Far:
        name = "far"

        def plan(self, frame, scene, rng, exclude=()):
            pose = _top_down((0.0, 0.0), z=3.0)
            return Grasps(pose[None], np.ones(1), np.full(1, 0.05), gripper="wide", method="far"), {"planner_s": 0.1}

    class Frame:
        class cloud:
            points = np.zeros((5, 3))

    pol = ReachPolicy(Far(), "ur5")
    assert pol.name == "far"
    grasps, info = pol.plan(Frame(), None, np.random.default_rng(0))
    assert not len(grasps) and grasps.reason.startswith(NOT_REACHABLE_PREFIX) and "out_of_workspace" in grasps.reason
    assert info["planner_s"] == 0.1 and info["robot_s"] >= 0
    grasps, _ = ReachPolicy(Far(), "none").plan(Frame(), None, np.random.default_rng(0))
    assert len(grasps) == 1


def _fake_future():
    rows = [{"planner": pl, "robot": rob, "attempts": 4, "successes": s, "success": 25.0 * s,
             "per_item": {"a": 25.0 * s}, "achievable": {"share": 100.0 * s / 4 / 0.8, "items": 1},
             "not_found": 0.0, "not_reachable": 0.0, "reasons": {"grasp not found": 4 - s}, "records": []}
            for pl, s in (("agile", 1), ("haf", 4)) for rob in FUTURE_ROBOTS]
    crow = {"policy": "x", "rounds": 1, "items": 6, "cleared_items": 2, "attempts": 4, "success_rate": 50.0,
            "percent_cleared": 33.3, "round_end": {"3 failures": 1}, "not_reachable": 1, "skipped": "",
            "not_found_details": ["no planner found a grasp"]}
    return {"present": True, "gripper": "wide", "items": ["a"], "attempts": 4, "totes": 1, "tote_items": [6, 10],
            "max_picks": None, "robots": {"none": "n", "baxter": "b", "ur5": "u"}, "imprecision": [0.01, 2.0],
            "seed": 0, "stage_s": {"isolated": 1.0}, "oracle": {"a": {"wide": {"liftable": True}}},
            "isolated": {"rows": rows, "calls": {"agile": [{"n": 1, "time_s": 2.0}]}, "stats": {}},
            "clutter": {"rows": [dict(crow, planner="haf", robot=r) for r in FUTURE_ROBOTS],
                        "calls": {"haf": [{"n": 3, "time_s": 1.0}]}, "stats": {}}}


def test_page_tables_goal_and_figure(tmp_path):
    fut = _fake_future()
    iso, clu = future_tables(fut)
    assert iso.count("\n") == 2 + 6 and clu.count("\n") == 2 + 3
    assert "| AGILE + wide | UR5 | 25.0 (1 / 4) | 31.2 | **no** |" in iso
    assert "| HAF + wide | no robot | 100.0 (4 / 4) | 125.0 | yes |" in iso
    assert "33.3 (2)" in clu
    line = future_goal_line(fut)
    assert line.count("not met") == 3 and line.count("(met)") == 3
    paths = write_future(fut, tmp_path)
    text = paths["future"].read_text()
    assert "## Isolated items" in text and "## Clutter" in text and "no planner found a grasp" in text
    assert paths["future_png"].stat().st_size > 5000
    assert "Not run" in write_future({}, tmp_path / "none", figures=False)["future"].read_text()


def test_future_params_validate_and_merge():
    with pytest.raises(InvalidParameterError, match="future_totes"):
        ExperimentParams(future_totes=-1)
    with pytest.raises(InvalidParameterError, match="future_attempts"):
        ExperimentParams(future_attempts=0)
    old = ExperimentResults(params=ExperimentParams(stages=("oracle",)))
    old.oracle = {"a": {}}
    new = ExperimentResults(params=ExperimentParams(stages=("future",)))
    new.future = _fake_future()
    new.stage_s["future"] = 3.0
    merged = merge_results(old, new)
    assert merged.future["present"] and merged.oracle == {"a": {}}
    assert merged.params.stages == ("oracle", "future") and merged.stage_s["future (re-measured)"] == 3.0
    assert merged.to_dict()["future"]["isolated"]["rows"][0]["planner"] == "agile"


def test_cli_runs_the_future_stage_alone(tmp_path):
    import json

    from graspkit.cli import main

    # composition_book does not suit ``wide`` and no tote is asked for: the stage runs, with nothing to measure
    assert main(["experiments", "--out", str(tmp_path), "--stages", "future", "--items", "composition_book",
                 "--future-totes", "0", "--future-attempts", "2", "--no-figures", "--no-progress"]) == 0
    doc = json.loads((tmp_path / "experiments.json").read_text())
    assert doc["params"]["stages"] == ["future"] and doc["params"]["future_totes"] == 0
    fut = doc["future"]
    assert fut["present"] and fut["items"] == [] and fut["attempts"] == 2 and fut["totes"] == 0
    assert fut["isolated"]["rows"] == [] and fut["clutter"]["rows"] == []
    assert "](future.md)" in (tmp_path / "index.md").read_text()
    assert "## Isolated items" in (tmp_path / "future.md").read_text()
