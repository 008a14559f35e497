"""The free-wrist UR5 with the wide gripper: model, IK round trip, reach filter, registry, study."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.grasp import Grasps
from graspkit.robot import filter_reachable
from graspkit.robot.arms import ROBOTS, check_robot, robot_workcell
from graspkit.robot.ik import IKParams, pregrasp_pose
from graspkit.robot.ur import HOME_Q, URMount, load_ur, solve_ur_ik
from graspkit.robot.ur_reach import ur_comfort, ur_workspace_mask
from graspkit.transforms import pose_from_rt, rot_x, rot_z


def top_down(p, yaw_deg: float) -> np.ndarray:
    return pose_from_rt(rot_z(np.radians(yaw_deg)) @ rot_x(np.pi), p)


def rotation_deg(A: np.ndarray, B: np.ndarray) -> float:
    c = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def test_model_limits_and_tool_mount() -> None:
    a = load_ur()
    assert a.model.nq == 6
    # the wrist joints turn two full turns each way: a free wrist
    np.testing.assert_allclose(a.lower[3:], -2 * np.pi)
    np.testing.assert_allclose(a.upper[3:], 2 * np.pi)
    # the tool centre point is the wide gripper's tool length along the flange z
    assert a.mount.tool_length == pytest.approx(0.15)
    for q in (HOME_Q, np.array([0.3, -1.2, 1.0, -0.4, 0.8, 2.0])):
        flange = a.fk(q, a.flange_frame)
        np.testing.assert_allclose(a.fk(q), flange @ a.mount.flange2tool, atol=1e-12)
    T = a.fk(HOME_Q)
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)  # home points the tool down
    assert not a.self_collision(HOME_Q)
    names = {g.name for g in a.geom_model.geometryObjects}
    assert {"tool_palm_0", "tool_fingers_0", "pedestal_0"} <= names
    with pytest.raises(InvalidParameterError, match="tool_length"):
        URMount(tool_length=0.0)


def test_wrist_centre_is_fixed_to_the_tool() -> None:
    a = load_ur()
    rng = np.random.default_rng(3)
    jid = a.model.getJointId("wrist_3_joint")
    for _ in range(5):
        q = a.lower + (a.upper - a.lower) * rng.random(6)
        T = a.fk(q)
        a.fk(q, a.flange_frame)  # runs the forward kinematics
        np.testing.assert_allclose(T[:3, :3] @ a.wrist_in_tool + T[:3, 3], a.data.oMi[jid].translation, atol=1e-9)


def test_ik_round_trip() -> None:
    """FK of random configurations -> IK -> FK within 1 mm and 0.5 degrees."""
    a = load_ur()
    rng = np.random.default_rng(11)
    params = IKParams(rot_tol=np.radians(0.5))
    ok = 0
    n = 60
    for _ in range(n):
        q = a.lower + (a.upper - a.lower) * rng.random(6)
        q[2] = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 2.8)  # elbow away from the stretched singularity
        target = a.fk(q)
        res = solve_ur_ik(target, a, params=params, rng=1)
        if res.success:
            ok += 1
            T = a.fk(res.q)
            assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-3
            assert rotation_deg(T, target) < 0.5
            assert a.within_limits(res.q)
    assert ok >= n - 2, f"{ok} of {n} round trips"


def test_reachable_top_down_tote_grasp_at_any_roll() -> None:
    wc = robot_workcell("ur5")
    rolls = np.arange(0.0, 360.0, 30.0)
    for local in ([0.0, 0.0, 0.05], [0.22, 0.12, 0.05], [-0.22, -0.12, 0.05]):  # centre, far and near corners
        g = Grasps(np.stack([top_down(local, r) for r in rolls]), gripper="wide")
        kept, rejected = filter_reachable(g, robot="ur5", cloud2base=wc.tote2base)
        assert len(kept) == len(rolls) and len(rejected) == 0, rejected.meta["reject_detail"]
        a = load_ur()
        T = wc.tote2base @ g.poses
        assert kept.meta["q"].shape == (len(rolls), 6)
        F = a.fk_batch(kept.meta["q"])
        np.testing.assert_allclose(F[:, :3, 3], T[:, :3, 3], atol=1e-3)
        P = a.fk_batch(kept.meta["q_pregrasp"])
        np.testing.assert_allclose(P[:, :3, 3], pregrasp_pose(T)[:, :3, 3], atol=1e-3)
        assert (kept.meta["comfort"] <= 0).all()
    assert kept.info["robot"].startswith("ur5")


def test_rejects_with_reasons() -> None:
    g = Grasps(np.array([top_down([2.0, 0.0, -0.3], 0.0),      # beyond reach
                         top_down([0.6, 0.0, -0.3], 45.0),     # fine
                         top_down([0.12, 0.0, -0.45], 0.0)]),  # against the pedestal
               gripper="wide")
    kept, rejected = filter_reachable(g, robot="ur5")
    assert kept.meta["source_index"].tolist() == [1]
    assert rejected.meta["source_index"].tolist() == [0, 2]
    assert rejected.meta["reject_reason"].tolist() == ["out_of_workspace", "self_collision"]
    assert "pedestal" in rejected.meta["reject_detail"][1]
    assert kept.info["rejected"] == {"out_of_workspace": 1, "self_collision": 1}
    none, _ = filter_reachable(g.take([0]), robot="ur5")
    assert len(none) == 0 and none.reason.startswith("grasp not reachable")
    assert not ur_workspace_mask(g.poses[:1], load_ur())[0]


def test_unknown_robot_names_the_known_ones() -> None:
    g = Grasps(np.array([top_down([0.6, 0.0, -0.3], 0.0)]))
    with pytest.raises(InvalidParameterError, match="known robots: baxter, ur5") as exc:
        filter_reachable(g, robot="kuka")
    assert "'kuka'" in str(exc.value)
    assert check_robot("UR5") == "ur5" and ROBOTS[0] == "baxter"
    with pytest.raises(InvalidParameterError, match="other_arm_q"):
        filter_reachable(g, robot="ur5", other_arm_q=np.zeros(7))


def test_baxter_stays_the_default() -> None:
    from graspkit.robot import load_workcell

    p = load_workcell().tote2base[:3, 3] + [0.0, 0.0, 0.05]
    g = Grasps(np.array([top_down(p, 90.0), top_down(p, 240.0)]), gripper="pincher")
    k1, r1 = filter_reachable(g, "left")
    k2, r2 = filter_reachable(g, "left", robot="baxter")
    assert k1.meta["q"].shape[1] == 7 and k1.info["robot"].startswith("baxter")
    np.testing.assert_array_equal(k1.meta["q"], k2.meta["q"])
    assert r1.meta["reject_reason"].tolist() == r2.meta["reject_reason"].tolist() == ["w1_dead_zone"]


def test_comfort_is_zero_at_home() -> None:
    a = load_ur()
    assert ur_comfort(HOME_Q, a) == 0.0
    assert ur_comfort(HOME_Q + 0.5, a) < ur_comfort(HOME_Q + 0.1, a) < 0
    with pytest.raises(InvalidParameterError):
        ur_comfort(np.zeros(7), a)


def test_workcell_puts_the_same_tote_in_front() -> None:
    wc = robot_workcell("ur5")
    assert wc.tote_inner_size == robot_workcell("baxter").tote_inner_size
    np.testing.assert_allclose(wc.tote2base[:3, :3], np.eye(3))
    assert 0.5 < wc.tote2base[0, 3] < 0.7 and wc.tote2base[2, 3] == pytest.approx(-0.33)


def test_reach_study_side_by_side(tmp_path, capsys) -> None:
    from graspkit.cli import main

    code = main(["robot", "reach-study", "--out", str(tmp_path), "--arms", "right", "--spacing", "0.2",
                 "--roll-step", "90", "--no-mounts", "--ik-trips", "20"])
    assert code == 0
    summary = json.loads((tmp_path / "reach_study.json").read_text())
    assert set(summary) >= {"right", "ur5"}
    assert set(summary["ur5"]) == {"free_wrist"}
    assert summary["ur5"]["free_wrist"]["reasons"]["w1_dead_zone"] == 0
    assert summary["ur5"]["free_wrist"]["reachable"] >= 0.95
    assert summary["ur5_ik_round_trip"]["n"] == 20 and summary["ur5_ik_round_trip"]["success"] >= 18
    assert "| ur5 (wide) | free_wrist |" in (tmp_path / "reach_study.md").read_text()
    assert (tmp_path / "reach_compare_map.png").stat().st_size > 10_000
    assert (tmp_path / "reach_compare_by_roll.png").stat().st_size > 10_000


def test_check_command_with_the_ur(tmp_path, capsys) -> None:
    from graspkit.cli import main

    wc = robot_workcell("ur5")
    g = Grasps(np.array([top_down([0.0, 0.0, 0.05], 200.0), top_down([1.5, 0.0, 0.05], 0.0)]), gripper="wide")
    f = tmp_path / "g.json"
    f.write_text(g.to_json())
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps(wc.tote2base.tolist()))
    assert main(["robot", "check", str(f), "--robot", "ur5", "--cloud2base", str(pose)]) == 0
    out = capsys.readouterr().out
    assert "1 of 2 grasps reachable by the ur5" in out and "out_of_workspace" in out
