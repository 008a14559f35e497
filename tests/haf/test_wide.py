"""HAF with the wide gripper (8.5 cm opening): the shipped model and a 6 cm box."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit
from graspkit.collision import swept_collisions
from graspkit.grippers import WIDE_PARALLEL
from graspkit.haf import MODEL_FILES, load_model

from agile._box import box_on_table, spans_the_6cm_side  # tests/ is on sys.path: the test folders are packages

YAW = 0.3


def test_the_wide_model_is_shipped_and_described() -> None:
    assert MODEL_FILES["wide"] == ("haf_svm_wide.npz", WIDE_PARALLEL.max_opening)
    m = load_model("wide")
    assert m is not load_model("pincher")
    assert m.meta["gripper"] == "wide" and m.meta["opening_m"] == pytest.approx(0.085)
    v = m.meta["validation"]
    assert v["precision"] >= 0.8 and v["recall"] >= 0.8
    assert m.meta["command"].startswith("graspkit train haf")


@pytest.mark.parametrize("yaw", [YAW, 1.2])
def test_wide_finds_top_down_grasps_across_the_6cm_side_of_a_box(yaw: float) -> None:
    pts = box_on_table(yaw)
    g = graspkit.plan_grasps(pts, method="haf", gripper="wide")
    assert len(g) > 0, g.reason
    ok = spans_the_6cm_side(g, WIDE_PARALLEL.max_opening, yaw)
    assert ok[0]  # the best grasp closes across the 6 cm with the fingers either side of the box
    np.testing.assert_allclose(g.poses[:, :3, 2], np.tile([0.0, 0.0, -1.0], (len(g), 1)), atol=1e-9)
    clear = ~swept_collisions(g.poses, WIDE_PARALLEL, pts, widths=g.widths).hit
    assert (ok & clear).any()


def test_pincher_finds_nothing_on_the_same_box() -> None:
    g = graspkit.plan_grasps(box_on_table(YAW), method="haf", gripper="pincher")
    assert not spans_the_6cm_side(g, 0.035, YAW).any()
