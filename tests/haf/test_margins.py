"""HAF's margins for the arm's error: material under shifted hands, tip height, pool fill, roll spread."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit
from graspkit.errors import InvalidParameterError
from graspkit.grasp import Grasps
from graspkit.grippers import PINCHER
from graspkit.haf import HAFDetectParams, HAFGridParams, height_grids, run_haf, spread_rolls
from graspkit.haf.detect import grasp_heights, material_margin, top_between_fingers
from graspkit.haf.synthetic import box, height_field_cloud


def test_material_margin_drops_the_edge_of_a_plate() -> None:
    """A 10 x 10 cm, 3 cm high block: centre cells keep material under every 1 cm shift, edge cells do not."""
    top = np.zeros((1, 20, 20))
    top[0, 5:15, 5:15] = 0.03
    cells = np.array([[0, 10, 10], [0, 5, 10], [0, 14, 14], [0, 6, 6]])
    h = np.full(4, 0.015)
    ok = material_margin(top, h, cells, 1, 0.005)
    assert ok.tolist() == [True, False, False, True]
    # no margin: every candidate stays; a bite above the material drops them all
    assert material_margin(top, h, cells, 0, 0.005).all()
    assert not material_margin(top, h, cells, 1, 0.02).any()


def test_tip_height_half_way_down_on_low_items() -> None:
    pts = height_field_cloud([box((0.0, -0.06), (0.10, 0.02, 0.03)), box((0.0, 0.06), (0.10, 0.02, 0.08))],
                             table=False, rng=0)
    grids = height_grids(pts, HAFGridParams(search_center=(0.0, 0.0, 0.0)))
    top = top_between_fingers(grids, PINCHER)
    h = grasp_heights(grids, PINCHER, HAFDetectParams(), top)
    old = grasp_heights(grids, PINCHER, HAFDetectParams(max_depth_fraction=1.0), top)
    low = (top > 0.025) & (top < 0.035)   # over the 3 cm block: half-way down, 1.5 cm
    high = top > 0.07                     # over the 8 cm block: 2 cm below the top, as haf_grasping
    assert low.any() and high.any()
    np.testing.assert_allclose(h[low], top[low] / 2, atol=1e-12)
    np.testing.assert_allclose(h[high], top[high] - 0.02, atol=1e-12)
    np.testing.assert_allclose(old[low], np.maximum(top[low] - 0.02, 0.005), atol=1e-12)
    assert (h >= 0.005 - 1e-12).all()


def test_margin_parameters_are_checked() -> None:
    with pytest.raises(InvalidParameterError, match="margin_cells"):
        HAFDetectParams(margin_cells=-1)
    with pytest.raises(InvalidParameterError, match="margin_bite"):
        HAFDetectParams(margin_bite=0.5)
    with pytest.raises(InvalidParameterError, match="max_depth_fraction"):
        HAFDetectParams(max_depth_fraction=0.0)


def test_margin_keeps_grasps_off_the_edges_of_a_flat_item() -> None:
    """A 12 x 12 cm, 2.5 cm high flat item: with the 1 cm margin every returned hand is 1 cm inside."""
    pts = height_field_cloud([box((0.0, 0.0), (0.12, 0.12, 0.025))], table=False, rng=4)
    res = run_haf(pts, gripper="pincher", rng=0)
    g = res.grasps
    assert len(g) >= 1 and res.grasps.info["dropped_margin"] > 0
    assert res.grasps.info["margin_cells"] == 2  # the item affords twice the 1 cm error
    top = top_between_fingers(res.grids, PINCHER)
    ok = material_margin(top, g.meta["grasp_height"], g.meta["cell"], 2, 0.005)
    assert ok.all()
    # a fixed margin is used as it is
    fixed = run_haf(pts, gripper="pincher", rng=0, margin_cells=1).grasps
    assert fixed.info["margin_cells"] == 1 and fixed.info["dropped_margin"] < res.grasps.info["dropped_margin"]
    # without the arm's error there is no margin to keep, and edge windows come back
    res0 = run_haf(pts, gripper="pincher", rng=0, imprecision=(0.0, 0.0), top_k=50)
    assert "dropped_margin" not in res0.grasps.info
    ok0 = material_margin(top_between_fingers(res0.grids, PINCHER), res0.grasps.meta["grasp_height"],
                          res0.grasps.meta["cell"], 1, 0.005)
    assert not ok0.all()


def test_pool_is_filled_when_the_svm_picks_collide() -> None:
    """A bar beside a wall of obstacles: the SVM's few picks may hit it, the pool still has others."""
    pts = height_field_cloud([box((0.0, 0.0), (0.15, 0.025, 0.04), 0.0)], table=False, rng=1)
    robust = graspkit.plan_grasps(pts, method="haf", gripper="pincher", rng=0)
    nominal = graspkit.plan_grasps(pts, method="haf", gripper="pincher", rng=0, rank="nominal")
    assert robust.info["pool"] > (nominal.scores > 0).sum()
    # nominal ranking keeps the SVM's own windows only (above min_score) when it has some
    assert (nominal.scores > 0).all()
    # a wall of obstacle points along one side of the bar drops the hands that reach over it
    xs = np.linspace(-0.1, 0.1, 60)
    zs = np.linspace(0.0, 0.3, 40)
    X, Z = np.meshgrid(xs, zs)
    wall = np.stack([X.ravel(), np.full(X.size, 0.03), Z.ravel()], axis=1)
    g = graspkit.plan_grasps(pts, method="haf", gripper="pincher", rng=0, obstacles=wall)
    assert len(g) >= 1 and sum(g.info["dropped"].values()) > 0


def _ranked(rolls_deg: list[float]) -> Grasps:
    n = len(rolls_deg)
    poses = np.repeat(np.eye(4)[None], n, axis=0)
    poses[:, 0, 3] = np.arange(n) * 0.05
    return Grasps.from_poses(poses, -np.arange(n, dtype=float), np.full(n, 0.035), method="haf",
                             gripper="pincher", meta={"roll": np.radians(rolls_deg)}, info={"note": "x"})


def test_spread_rolls_keeps_the_best_half_then_other_rolls() -> None:
    g = _ranked([0, 0, 0, 0, 0, 0, 15, 15, 30, 45, 0, 60])
    out = spread_rolls(g, 6)
    idx = np.round(out.positions[:, 0] / 0.05).astype(int)
    assert idx.tolist() == [0, 1, 2, 6, 8, 9]  # 3 best, then the best of rolls 15, 30, 45
    assert out.info == {"note": "x"}
    assert np.all(np.diff(out.scores) <= 0)
    # not enough other rolls: filled in rank order
    out = spread_rolls(_ranked([0, 0, 0, 0, 0, 0, 15]), 6)
    assert np.round(out.positions[:, 0] / 0.05).astype(int).tolist() == [0, 1, 2, 3, 4, 6]
    # a short list comes back whole
    assert len(spread_rolls(_ranked([0, 0]), 6)) == 2
