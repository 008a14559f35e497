"""``graspkit robot`` subcommands."""

from __future__ import annotations

import json

import numpy as np

import argparse

from graspkit.grasp import Grasps
from graspkit.robot.cli import register
from graspkit.transforms import pose_from_rt, rot_x, rot_z


def main(argv: list[str]) -> int:
    """``graspkit <argv>`` with only the robot subcommands (independent of other packages)."""
    parser = argparse.ArgumentParser(prog="graspkit")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


def test_check_command(tmp_path, capsys) -> None:
    poses = np.array([pose_from_rt(rot_z(np.radians(y)) @ rot_x(np.pi), [0.7, 0.0, -0.28]) for y in (30, 240)]
                     + [pose_from_rt(rot_x(np.pi), [-0.7, 0.0, 0.0])])
    f = tmp_path / "g.json"
    f.write_text(Grasps(poses, [3, 2, 1], gripper="pincher").to_json())
    out = tmp_path / "kept.json"
    assert main(["robot", "check", str(f), "--arm", "left", "--compensate", "none", "--json", str(out),
                 "--cloud2base", "identity"]) == 0
    text = capsys.readouterr().out
    assert "1 of 3 grasps reachable" in text and "w1_dead_zone" in text and "out_of_workspace" in text
    assert len(Grasps.from_json(out.read_text())) == 1
    # general compensation saves the 240 deg one
    assert main(["robot", "check", str(f), "--arm", "left", "--cloud2base", "identity"]) == 0
    assert "2 of 3 grasps reachable" in capsys.readouterr().out


def test_check_defaults_to_the_tote_pose(tmp_path, capsys) -> None:
    # Top-down grasps in the tote frame (floor centre, z up), 5 cm above the floor.
    poses = np.array([pose_from_rt(rot_x(np.pi), [x, y, 0.05]) for x in (-0.1, 0.0, 0.1) for y in (-0.05, 0.05)])
    f = tmp_path / "tote.json"
    f.write_text(Grasps(poses, np.arange(len(poses), 0, -1), gripper="pincher").to_json())
    assert main(["robot", "check", str(f), "--arm", "left"]) == 0
    default = capsys.readouterr().out
    assert main(["robot", "check", str(f), "--arm", "left", "--cloud2base", "identity"]) == 0
    identity = capsys.readouterr().out
    assert int(default.split(" of 6")[0].split()[-1]) >= 4   # the tote is in front of the arm
    assert "0 of 6 grasps reachable" in identity             # the base origin is inside the robot


def test_check_help_names_the_default_cloud2base(capsys) -> None:
    from graspkit.robot.workcell import CLOUD2BASE_HELP, default_cloud2base, load_workcell

    np.testing.assert_array_equal(default_cloud2base(), load_workcell().tote2base)
    try:
        main(["robot", "check", "--help"])
    except SystemExit:
        pass
    text = " ".join(capsys.readouterr().out.split())
    assert "workcell_arc2017.json" in text and "tote pose" in text
    assert "workcell_arc2017.json" in CLOUD2BASE_HELP


def test_reach_study_command(tmp_path, capsys) -> None:
    code = main(["robot", "reach-study", "--out", str(tmp_path), "--arms", "left", "--spacing", "0.2",
                 "--roll-step", "90", "--no-mounts"])
    assert code == 0
    summary = json.loads((tmp_path / "reach_study.json").read_text())
    assert set(summary["left"]) == {"stock", "thesis", "thesis_alg1", "thesis_alg1_rotation", "thesis_general",
                                "thesis_general_ik"}
    assert (tmp_path / "reach_map.png").stat().st_size > 10_000
    assert (tmp_path / "reach_by_roll.png").is_file()
    assert "| left (pincher) | thesis_general |" in (tmp_path / "reach_study.md").read_text()


def test_write_urdf_command(tmp_path, capsys) -> None:
    out = tmp_path / "b.urdf"
    assert main(["robot", "write-urdf", str(out), "--mount", "stock"]) == 0
    assert "left_tool_joint" in out.read_text() and "written" in capsys.readouterr().out
