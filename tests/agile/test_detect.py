"""AGILE detection through plan_grasps: ranking, handles, filters, reproducibility, errors."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit
from graspkit.agile import load_model, plan_agile, run_agile
from graspkit.errors import InvalidParameterError
from graspkit.grippers import PINCHER

from ._shapes import box_cloud, points_in_hand


def test_handle_cylinder_gives_hands_across_it_and_a_handle(handle_cylinder) -> None:
    pts, _ = handle_cylinder
    g = graspkit.plan_grasps(pts, method="agile", gripper="pincher", rng=0, viewpoint=(1.0, 0.0, 0.0),
                             num_samples=600, rank="nominal")  # the planner's own order: handles first
    assert len(g) > 0 and g.method == "agile" and g.gripper == "pincher"
    axis = np.array([0.0, 0.0, 1.0])
    assert np.median(np.abs(g.poses[:, :3, 1] @ axis)) > 0.95  # hand axis along the cylinder
    assert np.all(np.abs(g.closings @ axis) < 0.35)  # closing across it
    assert np.all(np.hypot(g.positions[:, 0], g.positions[:, 1]) < 0.01 + PINCHER.max_opening)
    hid = g.meta["handle_id"]
    assert (hid >= 0).sum() >= 1
    first_single = np.argmax(hid < 0) if (hid < 0).any() else len(hid)
    assert np.all(hid[:first_single] >= 0) and np.all(hid[first_single:] < 0)  # handles first
    assert np.all(np.diff(g.scores[:first_single]) <= 1e-12) and np.all(np.diff(g.scores[first_single:]) <= 1e-12)
    assert np.all((g.widths > 0.01) & (g.widths <= PINCHER.max_opening))
    res = run_agile(pts, gripper="pincher", rng=0, viewpoint=(1.0, 0.0, 0.0), num_samples=600, rank="nominal")
    np.testing.assert_array_equal(res.grasps.poses, g.poses)
    r = graspkit.plan_grasps(pts, method="agile", gripper="pincher", rng=0, viewpoint=(1.0, 0.0, 0.0),
                             num_samples=600)  # the default: by p_success, ties by the AGILE score
    assert np.all(np.diff(np.round(r.meta["p_success"], 3)) <= 0) and len(r) == len(g)
    inside = points_in_hand(g.poses, res.search.hand_points, res.search.hands.geometry)
    assert inside.max() == 0


def test_ten_cm_box_gives_no_pincher_hand() -> None:
    pts, _ = box_cloud(0.10, 0.003)
    g = plan_agile(pts, gripper=PINCHER, rng=0, num_samples=800)
    assert len(g) == 0 and g.reason


def test_reproducible_and_sample_count(handle_cylinder) -> None:
    pts, _ = handle_cylinder
    a = plan_agile(pts, rng=3, num_samples=150)
    b = plan_agile(pts, rng=3, num_samples=150)
    c = plan_agile(pts, rng=4, num_samples=150)
    np.testing.assert_array_equal(a.poses, b.poses)
    assert a.info["n_samples"] <= 150  # at most one per 8 mm cube
    assert plan_agile(pts, rng=3, num_samples=150, sample_spacing=None).info["n_samples"] == 150
    assert len(a) != len(c) or not np.array_equal(a.poses, c.poses)


def test_approach_and_workspace_filters(handle_cylinder) -> None:
    pts, _ = handle_cylinder
    up = np.array([0.0, 0.0, 1.0])
    g = plan_agile(pts, rng=0, num_samples=300, max_approach_angle_deg=60.0, up=up)
    assert np.all(g.approaches @ -up >= np.cos(np.radians(60.0)) - 1e-9)
    ws = ((-0.1, -0.1, 0.0), (0.1, 0.1, 0.1))
    g = plan_agile(pts, rng=0, num_samples=300, workspace=ws)
    assert len(g) and np.all(g.positions[:, 2] >= 0.0)


def test_errors(handle_cylinder) -> None:
    pts, _ = handle_cylinder
    with pytest.raises(InvalidParameterError, match="unknown AGILE parameter"):
        plan_agile(pts, num_sample=10)
    with pytest.raises(InvalidParameterError, match="two-finger"):
        graspkit.plan_grasps(pts, method="agile", gripper="vacuum")
    with pytest.raises(InvalidParameterError, match="workspace"):
        plan_agile(pts, workspace=(1, 2, 3))
    with pytest.raises(InvalidParameterError, match="antipodal_filter"):
        plan_agile(pts, antipodal_filter="some")


def test_shipped_models_have_sidecars() -> None:
    for name in ("pincher", "agile"):
        m = load_model(name)
        assert m.info["gripper"] == name
        v = m.info["validation"]
        assert 0.0 <= v["precision"] <= 1.0 and 0.0 <= v["recall"] <= 1.0
        assert m.info["counts"]["positive"] > 0 and "seed" in m.info
    assert load_model(PINCHER.with_(name="custom", max_opening=0.04)) is load_model("pincher")
