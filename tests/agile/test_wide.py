"""AGILE with the wide gripper (8.5 cm opening, 6 cm fingers): the shipped model and a 6 cm box."""

from __future__ import annotations

import argparse
import json
import shlex

import numpy as np
import pytest

import graspkit
from graspkit._cli_util import package_data_dir
from graspkit.agile import MODEL_FILES, load_model
from graspkit.collision import swept_collisions
from graspkit.grippers import WIDE_PARALLEL
from graspkit.training.cli import register

from ._box import box_and_table, box_on_table, spans_the_6cm_side

YAW = 0.3


@pytest.fixture(scope="module")
def box_grasps() -> tuple[np.ndarray, graspkit.Grasps]:
    pts = box_on_table(YAW)
    return pts, graspkit.plan_grasps(pts, method="agile", gripper="wide", rng=0)


def test_the_wide_model_is_shipped_registered_and_described() -> None:
    assert MODEL_FILES["wide"] == ("agile_svm_wide.npz", WIDE_PARALLEL.max_opening)
    m = load_model("wide")
    assert m is load_model(WIDE_PARALLEL)  # the wide spec gets its own model, not the closest opening's
    assert m is not load_model("agile")
    info = m.info
    assert info["gripper"] == "wide" and info["opening_m"] == pytest.approx(0.085)
    assert info["seed"] == 0 and info["data"]["scenes"] >= 100
    v = info["validation"]
    assert v["n_positive"] > 0 and v["precision"] >= 0.8 and v["recall"] >= 0.8
    # the sidecar's command is one of `graspkit train agile` and rebuilds this very model
    doc = json.loads((package_data_dir() / "agile_svm_wide.json").read_text())
    parser = argparse.ArgumentParser(prog="graspkit")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(shlex.split(doc["command"])[1:])
    assert args.train_command == "agile" and args.grippers == ["wide"]
    assert (args.seed, args.scenes, args.samples) == (doc["seed"], doc["data"]["scenes"],
                                                      doc["data"]["samples_per_scene"])


def test_wide_finds_grasps_across_the_6cm_side_of_a_box(box_grasps) -> None:
    pts, g = box_grasps
    assert len(g) > 0, g.reason
    ok = spans_the_6cm_side(g, WIDE_PARALLEL.max_opening, YAW)
    assert ok.any()
    # the best grasp is one of them, and most of the ranked ones too
    assert ok[0] and ok[:20].mean() >= 0.5
    # every hand holds what it encloses within the opening
    assert np.all(np.asarray(g.widths) <= WIDE_PARALLEL.max_opening + 1e-9)


def test_wide_allows_tilted_and_side_approaches_that_clear_the_table(box_grasps) -> None:
    pts, g = box_grasps
    ok = spans_the_6cm_side(g, WIDE_PARALLEL.max_opening, YAW)
    down = -g.poses[:, 2, 2]  # cosine of the angle between the approach and straight down
    assert (ok & (down < np.cos(np.deg2rad(30.0)))).any()  # tilted or from the side
    # at least one of them keeps the whole tool (fingers, palm, wrist) clear of the table and the box
    clear = ~swept_collisions(g.poses, WIDE_PARALLEL, pts, widths=g.widths).hit
    assert (ok & clear).any()


def test_wide_checked_against_the_table_as_obstacles() -> None:
    box, table = box_and_table(YAW)
    g = graspkit.plan_grasps(box, method="agile", gripper="wide", rng=0, obstacles=table)
    assert len(g) > 0, g.reason
    assert g.info["dropped"]["fingers"] + g.info["dropped"]["body"] > 0  # the table rules some hands out
    # what is left keeps the whole swept tool off the table, and closes across the 6 cm
    widths = np.minimum(g.widths, WIDE_PARALLEL.max_opening)
    assert not swept_collisions(g.poses, WIDE_PARALLEL, table, widths=widths).hit.any()
    ok = spans_the_6cm_side(g, WIDE_PARALLEL.max_opening, YAW)
    assert ok[0] and (ok & (-g.poses[:, 2, 2] < np.cos(np.deg2rad(30.0)))).any()
    assert np.all((g.meta["p_success"] >= 0) & (g.meta["p_success"] <= 1))


def test_wide_plans_with_its_model_not_the_agile_hand_one() -> None:
    pts = box_on_table(YAW, rng=1)
    own = graspkit.plan_grasps(pts, method="agile", gripper="wide", rng=2)
    other = graspkit.plan_grasps(pts, method="agile", gripper="wide", rng=2, model=package_data_dir() / "agile_svm_agile.npz")
    assert len(own) and len(other)
    assert not np.allclose(own.scores[: min(len(own), len(other))], other.scores[: min(len(own), len(other))])
