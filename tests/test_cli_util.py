"""The command lines' shared helpers: --param parsing, vectors, the grasp table."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from graspkit._cli_util import fmt_vec, grasp_table, package_data_dir, parse_params
from graspkit.errors import GraspkitError
from graspkit.grasp import Grasps


def test_parse_params_reads_json_values_and_keeps_other_text():
    got = parse_params(["radius=0.05", "planners=[\"cna\", \"haf\"]", "mode=fast", " n =3", "flag=true"])
    assert got == {"radius": 0.05, "planners": ["cna", "haf"], "mode": "fast", "n": 3, "flag": True}
    assert parse_params(None) == {}


def test_parse_params_rejects_an_item_without_equals():
    with pytest.raises(GraspkitError, match="NAME=VALUE.*'radius'"):
        parse_params(["radius"])


def test_fmt_vec_signs_and_rounds_to_millimetres():
    assert fmt_vec(np.array([0.0, -0.12345, 1.5])) == "(+0.000, -0.123, +1.500)"


def test_grasp_table_rows_follow_the_grasps_and_empty_says_why():
    poses = np.repeat(np.eye(4)[None], 3, axis=0)
    poses[:, 0, 3] = [0.1, 0.2, 0.3]
    grasps = Grasps(poses, np.array([0.9, 0.5, 0.1]), method="m", gripper="pincher")
    rows = grasp_table(grasps, top=2).splitlines()
    assert len(rows) == 3 and rows[1].split()[:3] == ["0", "0.9000", "(+0.100,"]
    assert rows[2].split()[1] == "0.5000"
    empty = Grasps.empty("nothing above the floor", method="m", gripper="vacuum")
    assert "no grasp: nothing above the floor" in grasp_table(empty)


def test_package_data_dir_holds_the_shipped_models():
    assert (package_data_dir() / "selector.json").is_file()


def test_the_helpers_import_nothing_but_errors():
    import graspkit._cli_util as mod

    tree = ast.parse(Path(mod.__file__).read_text())
    ours = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level]
    assert [n.module for n in ours] == ["errors"]
