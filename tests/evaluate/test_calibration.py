"""Calibration of p_success: the diagram, Brier and ECE math, obstacles in the trials, the command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspkit import planners
from graspkit.baseline import plan_centroid
from graspkit.cli import main
from graspkit.errors import InvalidParameterError
from graspkit.evaluate import isolated_trials
from graspkit.evaluate.calibration import calibration_pairs, reliability, run_calibration, write_calibration
from graspkit.evaluate.trials import TrialResults

STANDIN = "calib_standin"
NOPRED = "calib_nopred"
KNOWN_P = 0.7


@pytest.fixture()
def standin():
    """A planner with the robust contract: it takes ``obstacles=`` and returns ``meta["p_success"]``."""
    seen: list[dict] = []

    def plan(cloud, *, gripper, up, rng, obstacles=None, **params):
        obs = getattr(obstacles, "points", obstacles)  # plan_grasps hands over an ObstacleIndex
        seen.append({"points": np.asarray(cloud.points).copy(),
                     "obstacles": None if obs is None else np.asarray(obs).copy()})
        g = plan_centroid(cloud, gripper=gripper, up=up, rng=rng)
        g.meta["p_success"] = np.full(len(g), KNOWN_P)
        return g

    def plan_without_prediction(cloud, *, gripper, up, rng, obstacles=None, **params):
        g = plan_centroid(cloud, gripper=gripper, up=up, rng=rng)
        g.meta.pop("p_success", None)
        return g

    planners.register_planner(STANDIN, plan, default_gripper="vacuum")
    planners.register_planner(NOPRED, plan_without_prediction, default_gripper="vacuum")
    yield seen
    for name in (STANDIN, NOPRED):
        planners._REGISTRY.pop(name, None)
        planners.DEFAULT_GRIPPER.pop(name, None)


def test_reliability_matches_hand_computed_values():
    p = [0.05, 0.15, 0.15, 0.95, 0.95, 0.95, 1.0]
    y = [0, 1, 0, 1, 1, 0, 1]
    rel = reliability(p, y)
    assert rel.n == 7 and np.allclose(rel.edges, np.linspace(0, 1, 11))
    assert rel.counts.tolist() == [1, 2, 0, 0, 0, 0, 0, 0, 0, 4]  # 1.0 falls in the last, closed bin
    assert rel.mean_predicted[0] == pytest.approx(0.05) and rel.observed[0] == 0.0
    assert rel.mean_predicted[1] == pytest.approx(0.15) and rel.observed[1] == pytest.approx(0.5)
    assert rel.mean_predicted[9] == pytest.approx(0.9625) and rel.observed[9] == pytest.approx(0.75)
    assert np.isnan(rel.observed[2]) and np.isnan(rel.mean_predicted[5])
    # ECE = (1 * 0.05 + 2 * 0.35 + 4 * 0.2125) / 7; Brier = (0.0025 + 0.7225 + 0.0225 + 2 * 0.0025 + 0.9025) / 7
    assert rel.ece == pytest.approx(1.6 / 7)
    assert rel.brier == pytest.approx(1.655 / 7)
    assert rel.base_rate == pytest.approx(4 / 7) and rel.brier_base_rate == pytest.approx(4 / 7 * 3 / 7)
    assert reliability([0.1], [True]).counts[1] == 1  # a left edge belongs to the bin it opens
    perfect = reliability([0.0, 0.0, 1.0], [False, False, True])
    assert perfect.ece == 0.0 and perfect.brier == 0.0
    d = rel.to_dict()
    assert d["counts"][9] == 4 and d["observed"][2] is None and json.dumps(d)


def test_reliability_rejects_bad_input():
    with pytest.raises(InvalidParameterError, match="1.2"):
        reliability([0.5, 1.2], [0, 1])
    with pytest.raises(InvalidParameterError, match="2 values but outcome has 1"):
        reliability([0.5, 0.2], [0])
    with pytest.raises(InvalidParameterError, match="0/1"):
        reliability([0.5], [2])
    with pytest.raises(InvalidParameterError, match="bins"):
        reliability([0.5], [1], bins=0)
    empty = reliability([], [])
    assert empty.n == 0 and np.isnan(empty.ece) and empty.counts.sum() == 0


def test_trials_pass_the_rest_of_the_frame_and_record_p_success(standin):
    res = isolated_trials(STANDIN, ["expo_eraser"], "vacuum", attempts=2, rng=3, obstacles=True, progress=False)
    assert res.config["obstacles"] is True and len(standin) == 2
    for call, rec in zip(standin, res.records):
        seg, obs = call["points"], call["obstacles"]
        assert obs is not None and obs.shape[1] == 3 and len(obs) == rec.n_obstacles > 10 * len(seg)
        # the same (world) frame as the segment, and disjoint from it: the tote around the item
        assert np.ptp(obs[:, 0]) > 0.4 > 0.2 > np.ptp(seg[:, 0]) and obs[:, 2].max() > seg[:, 2].max() + 0.05
        assert abs(np.median(obs[:, 2]) - np.median(seg[:, 2])) < 0.1  # mostly floor, not a shifted frame
        seg_keys = {tuple(r) for r in np.round(seg, 9)}
        assert not any(tuple(r) in seg_keys for r in np.round(obs, 9))
        assert rec.executed_pose is not None and rec.p_success == pytest.approx(KNOWN_P)
    off = isolated_trials(STANDIN, ["expo_eraser"], "vacuum", attempts=1, rng=3, obstacles=False, progress=False)
    assert standin[-1]["obstacles"] is None and off.records[0].n_obstacles == 0
    assert off.config["obstacles"] is False
    # without a planner prediction the record says NaN, and it survives the JSON round trip as NaN
    plain = isolated_trials(NOPRED, ["expo_eraser"], "vacuum", attempts=1, rng=3, progress=False)
    assert np.isnan(plain.records[0].p_success)
    back = TrialResults.from_dict(json.loads(json.dumps(res.to_dict())))
    assert back.records[0].p_success == pytest.approx(KNOWN_P)
    assert json.loads(json.dumps(plain.to_dict()))["records"][0]["p_success"] is None
    assert np.isnan(TrialResults.from_dict(plain.to_dict()).records[0].p_success)


def test_calibration_run_pools_the_executed_grasps(standin, tmp_path):
    run = run_calibration([(STANDIN, "vacuum"), (NOPRED, "vacuum")], ["composition_book", "mesh_cup"], 2, rng=7,
                          obstacles=True, progress=False)
    assert run.config["imprecision"] == {"position_error_m": 0.01, "angle_error_deg": 2.0}
    p, y, lab = calibration_pairs(run.results)
    # the second planner gives no p_success: only the stand-in's executed grasps count
    assert len(p) == 4 and set(lab) == {"calib_standin with vacuum"} and np.all(p == KNOWN_P)
    s = run.summary()
    pooled = s["pooled"]
    rate = float(np.mean(y))
    assert pooled["counts"][7] == 4 and pooled["ece"] == pytest.approx(abs(KNOWN_P - rate))
    assert pooled["brier"] == pytest.approx(np.mean((KNOWN_P - y) ** 2))
    assert s["strategies"]["calib_nopred with vacuum"]["n"] == 0
    assert s["strategies"]["calib_nopred with vacuum"]["attempts"] == 4
    paths = write_calibration(run, tmp_path, command="test")
    assert paths["png"].stat().st_size > 1000
    md = paths["md"].read_text()
    assert "| all (pooled) | 8 | 4 |" in md and "10 equal-width bins" in md
    doc = json.loads(paths["json"].read_text())
    assert len(doc["pairs"]) == 4 and doc["pooled"]["n"] == 4


def test_cli_calibration_writes_the_diagram(standin, tmp_path, capsys):
    rc = main(["evaluate", "--calibration", "--planner", STANDIN, "--gripper", "vacuum", "--items", "expo_eraser",
               "--attempts", "1", "--seed", "2", "--obstacles", "--out", str(tmp_path), "--no-progress"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "pooled" in text and "executed with p_success     1" in text
    assert (tmp_path / "calibration.png").exists()
    md = (tmp_path / "calibration.md").read_text()
    assert "--angle-error-deg 2" in md and "obstacles on" in md
