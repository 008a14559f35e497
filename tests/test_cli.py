"""Tests of the ``graspkit`` command (info, plan --method centroid, demo), run in-process."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from graspkit.cli import main
from graspkit.cloud.io import read_cloud, write_cloud
from graspkit.grasp import Grasps


def _vec(line: str) -> np.ndarray:
    return np.array([float(v) for v in re.findall(r"[-+]\d+\.\d+", line)])


def test_info_on_an_organized_pcd(real_data, capsys):
    path = real_data / "clouds" / "pcl" / "test0.pcd"
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    cloud = read_cloud(path)
    assert f"points:     307200 ({int(cloud.finite_mask.sum())} finite)" in out
    assert "organized:  yes, 640 x 480" in out
    assert "fields:     x y z label rgb alpha" in out
    lo, hi = cloud.bounds()
    lines = {ln.split(":")[0]: ln for ln in out.splitlines()}
    np.testing.assert_allclose(_vec(lines["bounds min"]), lo, atol=6e-4)
    np.testing.assert_allclose(_vec(lines["bounds max"]), hi, atol=6e-4)


def test_info_on_an_unorganized_ply(tmp_path, capsys):
    path = tmp_path / "c.ply"
    write_cloud(path, np.array([[0, 0, 0], [0.1, 0.2, 0.3], [np.nan, 0, 0]]))
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "points:     3 (2 finite)" in out and "organized:  no" in out
    assert "extent:     (+0.100, +0.200, +0.300)" in out


def test_info_reports_bad_files_without_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.pcd"
    bad.write_bytes(b"# .PCD v.7\nFIELDS x y z\nPOINTS 9\nDATA binary\n\x00\x01")
    assert main(["info", str(bad)]) == 2
    assert "bad.pcd" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "missing.pcd")]) == 2
    assert "missing.pcd" in capsys.readouterr().err
    assert main(["info", str(tmp_path)]) == 2  # a directory
    assert "error" in capsys.readouterr().err


def test_plan_centroid_json_is_parseable(real_data, capsys):
    path = real_data / "clouds" / "haf" / "pcd2.pcd"
    assert main(["plan", str(path), "--method", "centroid", "--json"]) == 0
    out = capsys.readouterr().out
    doc = json.loads(out)
    assert doc["method"] == "centroid" and doc["gripper"] == "vacuum"
    grasps = Grasps.from_json(out)
    assert len(grasps) == 1
    pts = read_cloud(path).points
    # top-down at the centroid, on the object's top
    np.testing.assert_allclose(grasps[0].approach, [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(grasps[0].position[:2], pts[:, :2].mean(axis=0), atol=1e-9)
    assert pts[:, 2].min() < grasps[0].position[2] <= pts[:, 2].max() + 1e-9


def test_plan_centroid_table_and_gripper(real_data, capsys):
    path = real_data / "clouds" / "gpd" / "krylon.pcd"
    assert main(["plan", str(path), "--method", "centroid", "--gripper", "pincher", "--up", "0", "0", "1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("centroid / pincher: 1 grasp(s)")
    assert re.search(r"^\s+0\s+1\.0000\s+\(", out, re.MULTILINE)


def test_plan_unknown_method_is_an_error(real_data, capsys):
    path = real_data / "clouds" / "haf" / "pcd2.pcd"
    assert main(["plan", str(path), "--method", "nosuch"]) == 2
    assert "nosuch" in capsys.readouterr().err


def test_demo_prints_a_table(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "graspkit demo: 5088 points" in out
    lines = out.splitlines()
    header = next(i for i, ln in enumerate(lines) if ln.startswith("planner"))
    assert set(lines[header + 1]) == {"-"}
    rows = [ln for ln in lines[header + 2 :] if ln.strip()]
    assert rows and rows[0].split()[:3] == ["centroid", "vacuum", "1"]
    for row in rows:
        assert row.split()[0] in {"centroid", "cna", "haf", "agile"} or row.split()[0].isidentifier()


def test_no_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as err:
        main([])
    assert err.value.code == 2


def test_help_lists_the_registered_methods_and_grippers_without_importing_planners():
    import subprocess
    import sys

    code = ("import sys\nfrom graspkit.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print('LOADED', sorted(m for m in sys.modules if m.startswith('graspkit.')))\n"
            "from graspkit.planners import planner_names\nfrom graspkit.grippers import GRIPPERS\n"
            "print('NAMES', ','.join(planner_names()))\nprint('GRIPPERS', ','.join(GRIPPERS))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    lines = {ln.split(" ", 1)[0]: ln.split(" ", 1)[1] for ln in out.splitlines() if ln.startswith(("LOADED", "NAMES",
                                                                                                     "GRIPPERS"))}
    epilog = out[out.index("methods (default gripper):"):out.index("LOADED")]
    names = lines["NAMES"].split(",")
    assert {"centroid", "cna", "haf", "agile", "clutter"} <= set(names)
    for name in names:
        assert name in epilog
    assert f"grippers: {', '.join(lines['GRIPPERS'].split(','))}" in epilog
    for heavy in ("graspkit.cna", "graspkit.haf", "graspkit.agile", "graspkit.baseline", "graspkit.evaluate",
                  "graspkit.scene", "graspkit.robot", "graspkit.strategy", "graspkit.training", "graspkit.experiments"):
        assert f"'{heavy}" not in lines["LOADED"], f"--help imported {heavy}"


def test_every_lazy_command_registers_what_the_table_promises():
    import argparse
    import importlib

    from graspkit.cli import COMMANDS

    for name, (module_name, help_text) in COMMANDS.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(module_name).register(sub)
        assert name in sub.choices, f"{module_name} does not add {name!r}"
        shown = {a.dest: a.help for a in sub._choices_actions}
        assert shown[name] == help_text, f"--help shows {help_text!r} for {name}, the command says {shown[name]!r}"


def test_a_full_parser_has_every_command_and_each_subcommand_parses():
    from graspkit.cli import COMMANDS, build_parser

    parser = build_parser()
    args = parser.parse_args(["train", "haf", "--scenes", "3"])
    assert args.train_command == "haf" and args.scenes == 3 and args.labels == "outcome"
    args = parser.parse_args(["train", "selector", "--attempts", "2"])
    assert args.train_command == "selector" and args.attempts == 2
    args = parser.parse_args(["train", "agile", "--grippers", "pincher"])
    assert args.grippers == ["pincher"] and args.samples == 500
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(COMMANDS) <= set(sub.choices)
    for name in COMMANDS:  # the real parsers, not the --help placeholders
        assert any(a.dest != "help" for a in sub.choices[name]._actions), name


@pytest.mark.parametrize("method", ["centroid", "clutter"])
def test_plot_of_a_method_without_a_figure_says_so_in_one_line(real_data, tmp_path, capsys, method):
    out = tmp_path / "fig.png"
    rc = main(["plan", str(real_data / "clouds" / "haf" / "pcd2.pcd"), "--method", method, "--plot", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert err.count("\n") == 1 and f"method {method!r} has no --plot figure" in err
    assert "cna" in err and "haf" in err and "agile" in err


def test_train_without_a_model_prints_its_help(capsys):
    assert main(["train"]) == 0
    out = capsys.readouterr().out
    assert "haf" in out and "agile" in out and "selector" in out
