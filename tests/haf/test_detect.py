"""Tests of graspkit.haf.detect and plan_haf on synthetic scenes with known answers."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit
from graspkit.errors import InvalidParameterError
from graspkit.haf import run_haf
from graspkit.haf.detect import SMOOTHING_KERNEL, hand_cells, rank_cells, smooth_values, evaluated_windows
from graspkit.haf.grid import height_grids
from graspkit.haf.params import HAFDetectParams, HAFGridParams
from graspkit.haf.synthetic import box, height_field_cloud
from graspkit.grippers import PINCHER, WIDE_PARALLEL


def _bar(yaw: float = 0.3, center=(0.0, 0.0), width: float = 0.02, rng: int = 0) -> np.ndarray:
    return height_field_cloud([box(center, (0.15, width, 0.04), yaw)], table=False, rng=rng)


def test_smoothing_kernel_is_5_by_9_centre_heaviest() -> None:
    assert SMOOTHING_KERNEL.shape == (5, 9)
    assert SMOOTHING_KERNEL[2, 4] == SMOOTHING_KERNEL.max()
    np.testing.assert_array_equal(SMOOTHING_KERNEL, SMOOTHING_KERNEL[::-1, ::-1])


def test_smoothing_of_a_single_tested_cell() -> None:
    vals = np.zeros((1, 20, 20))
    tested = np.zeros_like(vals, dtype=bool)
    tested[0, 10, 10] = True
    vals[0, 10, 10] = 2.0
    p = HAFDetectParams(unevaluated_value=-1.0)
    s = smooth_values(vals, tested, p)
    k = SMOOTHING_KERNEL / SMOOTHING_KERNEL.sum()
    assert s[0, 10, 10] == pytest.approx(2.0 * k[2, 4] - (1 - k[2, 4]))
    assert np.isneginf(s[0, 0, 0])


def test_rank_cells_longest_run_middle_wins_ties() -> None:
    s = np.full((2, 5, 12), -np.inf)
    s[0, 1, 2:5] = 1.0   # run of 3
    s[0, 3, 3:9] = 1.0   # run of 6: its middle is col 3 + (6 - 1) // 2 = 5
    s[1, 2, 0:2] = 0.5
    s[1, 2, 2] = 0.7
    cells, vals, lengths = rank_cells(s)
    assert tuple(cells[0]) == (0, 3, 5) and lengths[0] == 6 and vals[0] == 1.0
    assert tuple(cells[1]) == (0, 1, 3) and lengths[1] == 3
    assert tuple(cells[2]) == (1, 2, 2) and vals[2] == pytest.approx(0.7)
    assert tuple(cells[3]) == (1, 2, 0) and lengths[3] == 2


def test_windows_tested_only_where_there_is_height() -> None:
    pts = np.array([[0.0, 0.0, 0.05], [0.005, 0.005, 0.05]])
    g = height_grids(pts, HAFGridParams(search_center=(0.0, 0.0, 0.0)))
    t = evaluated_windows(g, (0.32, 0.44), HAFDetectParams())
    r, i, j = np.nonzero(t)
    assert len(r) > 0
    # every tested cell is within the 8 x 8 neighbourhood of the data, and inside the inner rectangle
    xy = g.base_coordinates(r, i, j)
    assert (np.linalg.norm(xy, axis=1) <= 0.045 * np.sqrt(2) + 0.01).all()
    assert (np.abs(xy[:, 0]) <= 0.16 - 0.07 + 1e-9).all()
    assert not evaluated_windows(g, (0.32, 0.44), HAFDetectParams(occupancy_min=10.0)).any()


def test_hand_cells_of_the_two_grippers() -> None:
    assert hand_cells(PINCHER, 0.01) == (1, 1, 1)
    assert hand_cells(WIDE_PARALLEL, 0.01) == (3, 1, 1)


@pytest.mark.parametrize("yaw", [0.0, 0.3, 1.2])
def test_bar_gives_grasp_closing_across_it(yaw: float) -> None:
    pts = _bar(yaw)
    g = graspkit.plan_grasps(pts, method="haf", gripper="pincher")
    assert len(g) >= 1
    best = g[0]
    bar_axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    # closes across the bar (within one roll step), approaches straight down
    assert abs(best.closing @ bar_axis) < np.sin(np.deg2rad(20))
    np.testing.assert_allclose(best.approach, [0, 0, -1], atol=1e-12)
    # on the bar: laterally within 1 cm of its centre line, within its length, fingertips below its top
    rel = best.position[:2]
    across = np.array([-np.sin(yaw), np.cos(yaw)])
    assert abs(rel @ across) <= 0.01
    assert abs(rel @ bar_axis[:2]) <= 0.075
    assert 0.0 < best.position[2] < 0.04
    assert best.width == pytest.approx(PINCHER.max_opening)
    # the windows the SVM accepts first, each group ranked by the chance of success
    accepted = g.scores > 0
    assert not np.any(np.diff(accepted.astype(int)) > 0)
    for grp in (accepted, ~accepted):
        assert np.all(np.diff(np.round(g.meta["p_success"][grp], 3)) <= 0)
    n = graspkit.plan_grasps(pts, method="haf", gripper="pincher", rank="nominal")
    assert np.all(np.diff(n.scores) <= 0)  # the SVM's own order


def test_wide_box_no_pincher_grasp_but_wide_grasp() -> None:
    """A 10 cm long, 6 cm wide box: too wide for the 3.5 cm Pincher either way, fine for 8.5 cm."""
    yaw = 0.2
    pts = height_field_cloud([box((0.0, 0.0), (0.10, 0.06, 0.05), yaw)], table=False, rng=1)
    g = graspkit.plan_grasps(pts, method="haf", gripper="pincher", rng=0)
    # the SVM is unsure: its best windows come back, flagged, and none is likely to hold
    assert g.info["unsure"] is True and "min_score" in g.info["note"]
    w = graspkit.plan_grasps(pts, method="haf", gripper="wide", rng=0)
    assert len(w) >= 1 and w.info["unsure"] is False
    assert g.meta["p_success"].max() < w.meta["p_success"].max()
    w = graspkit.plan_grasps(pts, method="haf", gripper="wide", rng=0, rank="nominal")
    # the SVM's best wide grasp is over the box and closes across its 6 cm width
    assert np.abs(w.positions[0, :2]).max() <= 0.05
    across = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    assert abs(w[0].closing @ across) > np.cos(np.deg2rad(20))


def test_two_bars_both_found_best_first() -> None:
    pts = height_field_cloud([box((0.0, -0.07), (0.15, 0.02, 0.04)), box((0.0, 0.07), (0.15, 0.02, 0.05))],
                             table=False, rng=2)
    g = graspkit.plan_grasps(pts, method="haf", gripper="pincher", top_k=10)
    assert len(g) >= 2
    accepted = g.scores > 0  # the SVM's grasps come first, on a bar's centre line
    assert accepted[0] and not np.any(np.diff(accepted.astype(int)) > 0)
    off = np.abs(np.abs(g.positions[:, 1]) - 0.07)
    assert (off[accepted] <= 0.012).all()
    assert (off <= 0.02).all()  # the other rolls' best grasps (spread_rolls) are on a bar too
    sides = np.sign(g.positions[accepted, 1])
    assert {-1.0, 1.0} <= set(sides.tolist())
    for grp in (accepted, ~accepted):
        assert np.all(np.diff(np.round(g.meta["p_success"][grp], 3)) <= 0)


def test_result_fields_and_params() -> None:
    res = run_haf(_bar(), gripper="pincher", top_k=3)
    g = res.grasps
    assert len(g) <= 3
    assert res.tested.shape == res.values.shape == res.smoothed.shape == (13, 56, 56)
    assert np.isfinite(res.values[res.tested]).all()
    assert {"roll", "cell", "grasp_height", "svm_value"} <= set(g.meta)
    assert g.info["n_tested"] == int(res.tested.sum())
    # rolls of returned grasps are among the 13 tested
    assert np.isin(np.round(np.rad2deg(g.meta["roll"])), np.arange(0, 181, 15)).all()


def test_bad_inputs() -> None:
    with pytest.raises(InvalidParameterError, match="two-finger"):
        graspkit.plan_grasps(_bar(), method="haf", gripper="vacuum")
    with pytest.raises(InvalidParameterError, match="unknown HAF parameter"):
        graspkit.plan_grasps(_bar(), method="haf", gripper="pincher", bogus=1)
    with pytest.raises(InvalidParameterError, match="top_k"):
        graspkit.plan_grasps(_bar(), method="haf", gripper="pincher", top_k=0)


def test_nothing_in_search_area_is_an_empty_result() -> None:
    pts = _bar()
    g = graspkit.plan_grasps(pts, method="haf", gripper="pincher", search_center=(0.25, 0.0, 0.0))
    assert len(g) == 0
    assert "search area" in g.reason or "scored" in g.reason
