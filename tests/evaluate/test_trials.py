"""Isolated-item trials: the protocol, robot imprecision, item selection, typed errors."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError, UnknownItemError, UnknownMethodError
from graspkit.evaluate import ImprecisionParams, isolated_trials, perturb_poses
from graspkit.evaluate.reasons import GRASP_NOT_FOUND, IMPRECISION, NOT_REACHABLE, REASONS, TEXTURE
from graspkit.evaluate.trials import resolve_items, strategy_label
from graspkit.grasp import Grasps
from graspkit.transforms import check_pose



def test_end_to_end_centroid_baseline(centroid_run):
    res = centroid_run
    assert res.items == ["composition_book", "mesh_cup"] and len(res.records) == 4  # the shared centroid_run
    per_item = res.per_item()
    assert per_item["mesh_cup"] == 0.0  # porous: thesis Table 4.6, "unfeasible texture for vacuum"
    assert per_item["composition_book"] == 100.0
    assert res.average == pytest.approx(50.0)
    counts = res.reason_counts()
    assert list(counts) == list(REASONS)
    assert counts[TEXTURE] == 2 and sum(counts.values()) == 2
    for r in res.records:
        assert r.n_points > 100 and r.n_grasps == 1 and r.sim_s > 0
        check_pose(np.array(r.pose))
    assert res.label == "Centroid with vacuum"


def test_trials_are_deterministic_and_independent_of_the_item_subset(centroid_run):
    again = isolated_trials("centroid", ["mesh_cup"], "vacuum", attempts=2, rng=7, progress=False)
    first = [r for r in centroid_run.records if r.item == "mesh_cup"]
    assert [r.executed_pose for r in again.records] == [r.executed_pose for r in first]
    assert [r.detail for r in again.records] == [r.detail for r in first]
    other = isolated_trials("centroid", ["mesh_cup"], "vacuum", attempts=1, rng=8, progress=False)
    assert other.records[0].pose != first[0].pose


def test_planners_see_the_same_scenes_under_one_seed():
    seen = []

    def spy(cloud, *, gripper, up, rng, obstacles=None):
        seen.append(np.asarray(cloud.points).copy())
        return Grasps.empty("spy")

    def spy2(cloud, *, gripper, up, rng, obstacles=None):
        seen.append(np.asarray(cloud.points).copy())
        rng.random(100)  # consuming planner randomness must not change the scenes
        return Grasps.empty("spy")

    isolated_trials(spy, ["expo_eraser"], "vacuum", attempts=1, rng=3, progress=False)
    isolated_trials(spy2, ["expo_eraser"], "vacuum", attempts=1, rng=3, progress=False)
    assert np.array_equal(seen[0], seen[1])


def test_no_grasp_and_unreachable_reasons():
    res = isolated_trials(lambda cloud, **kw: Grasps.empty("nothing planar"), ["expo_eraser"], "vacuum",
                          attempts=1, rng=0, progress=False)
    assert res.records[0].reason == GRASP_NOT_FOUND and "nothing planar" in res.records[0].detail

    def reject_all(grasps, gripper):
        rejected = Grasps.from_poses(grasps.poses, meta={"reject_reason": np.array(["W1 dead zone"] * len(grasps))})
        return Grasps.empty("none reachable"), rejected

    res = isolated_trials("centroid", ["expo_eraser"], "vacuum", attempts=1, rng=0, robot=reject_all, progress=False)
    assert res.records[0].reason == NOT_REACHABLE and "W1 dead zone" in res.records[0].detail
    res = isolated_trials("centroid", ["expo_eraser"], "vacuum", attempts=1, rng=0,
                          robot=lambda g, spec: (g, Grasps.empty("")), progress=False)
    assert res.records[0].success


def test_baxter_reachability_filter_in_the_loop():
    res = isolated_trials("centroid", ["crayons"], "vacuum", attempts=1, rng=0, robot=True, progress=False)
    rec = res.records[0]
    assert res.config["robot"] is True and rec.robot_s > 0
    assert rec.success or rec.reason in (NOT_REACHABLE, IMPRECISION), rec.detail


def test_imprecision_is_blamed_only_when_the_planned_pose_works():
    big = ImprecisionParams(position_error_m=0.06, angle_error_deg=3.0)
    res = isolated_trials("centroid", ["expo_eraser"], "vacuum", attempts=4, rng=1, noise=big, progress=False)
    blamed = [r for r in res.records if r.reason == IMPRECISION]
    assert blamed, [r.detail for r in res.records]
    assert all(r.nominal_success for r in blamed)
    assert all("off the planned pose" in r.detail for r in blamed)
    exact = isolated_trials("centroid", ["expo_eraser"], "vacuum", attempts=1, rng=1,
                            noise=ImprecisionParams(0.0, 0.0), progress=False)
    assert all(r.pose == r.executed_pose for r in exact.records)


def test_perturbation_statistics():
    params = ImprecisionParams(position_error_m=0.01, angle_error_deg=1.0)
    poses = np.repeat(np.eye(4)[None], 20000, axis=0)
    out = perturb_poses(poses, params, rng=0)
    check_pose(out)
    err = np.linalg.norm(out[:, :3, 3], axis=1)
    assert err.mean() == pytest.approx(0.01, rel=0.03)  # the mean error is the configured 1 cm
    ang = np.degrees(np.arccos(np.clip((np.trace(out[:, :3, :3], axis1=1, axis2=2) - 1) / 2, -1, 1)))
    assert ang.mean() == pytest.approx(1.0, rel=0.05)
    assert np.array_equal(perturb_poses(np.eye(4), params, rng=5), perturb_poses(np.eye(4), params, rng=5))


def test_item_selection():
    assert len(resolve_items("all")) == 40
    vac = resolve_items("compatible", "vacuum")
    pin = resolve_items("compatible", "pincher")
    from graspkit.scene import load_catalog

    cat = load_catalog()
    assert vac == [n for n, s in cat.items() if s.vacuum] and pin == [n for n, s in cat.items() if s.pincher]
    # thesis Table 4.1 marks 24 vacuum items (its total row says 25) and 11 Pincher items
    assert 24 <= len(vac) <= 25 and len(pin) == 11
    assert resolve_items("expo_eraser, crayons") == ["expo_eraser", "crayons"]
    with pytest.raises(UnknownItemError):
        resolve_items("no_such_item")
    with pytest.raises(InvalidParameterError):
        isolated_trials("centroid", ["crayons"], "vacuum", attempts=0)
    with pytest.raises(UnknownMethodError):
        isolated_trials("no_such_planner", ["crayons"], "vacuum", attempts=1)
    assert strategy_label("haf", "pincher") == "HAF with Pincher"


def test_a_planner_that_chooses_its_gripper_is_judged_with_it():
    from graspkit.evaluate import isolated_trials
    calls = []

    def always_pincher(cloud, *, gripper, up, rng, obstacles=None):
        from graspkit import plan_grasps

        calls.append(gripper.name)
        return plan_grasps(cloud, method="cna", gripper="pincher", rng=rng)

    res = isolated_trials(always_pincher, ["white_facecloth"], "vacuum", 1, rng=0, obstacles=False, progress=False)
    rec = res.records[0]
    assert calls == ["vacuum"]
    assert rec.gripper == "pincher" and rec.to_dict()["gripper"] == "pincher"
