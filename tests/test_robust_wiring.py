"""The robust keywords through every planner: obstacles drop swept-tool collisions, p_success ranks."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit
from graspkit.collision import SweepParams, swept_collisions
from graspkit.errors import InvalidParameterError
from graspkit.grippers import get_gripper


def _box_top(center, size, n=6000, rng=0):
    gen = np.random.default_rng(rng)
    sx, sy, sz = size
    top = gen.uniform(-0.5, 0.5, (n, 2)) * [sx, sy]
    pts = np.column_stack([top, np.full(n, sz)]) + np.asarray(center)
    return pts + gen.normal(0, 0.0007, pts.shape)


def _wall_above(x, z0, rng=1):
    """A vertical sheet of points at ``x``, from ``z0`` up to 0.6 m (3 mm spacing)."""
    yy, zz = np.meshgrid(np.arange(-0.2, 0.2, 0.003), np.arange(z0, 0.6, 0.003))
    return np.column_stack([np.full(yy.size, x), yy.ravel(), zz.ravel()])


def _tote(size=(0.30, 0.24, 0.20), step=0.005):
    """Floor and four walls of an open box, floor at z = 0, centred on the origin, as points."""
    sx, sy, sz = size
    xs, ys = (np.arange(-s / 2, s / 2 + 1e-9, step) for s in (sx, sy))
    zs = np.arange(0, sz + 1e-9, step)
    fx, fy = np.meshgrid(xs, ys)
    parts = [np.column_stack([fx.ravel(), fy.ravel(), np.zeros(fx.size)])]
    for x in (-sx / 2, sx / 2):
        yy, zz = np.meshgrid(ys, zs)
        parts.append(np.column_stack([np.full(yy.size, x), yy.ravel(), zz.ravel()]))
    for y in (-sy / 2, sy / 2):
        xx, zz = np.meshgrid(xs, zs)
        parts.append(np.column_stack([xx.ravel(), np.full(xx.size, y), zz.ravel()]))
    return np.vstack(parts)


BOX = _box_top((0.0, 0.0, 0.0), (0.14, 0.06, 0.05))  # a 14 x 6 cm box 5 cm tall (its top only)
BAR = _box_top((0.0, 0.0, 0.0), (0.15, 0.02, 0.04), rng=3)


@pytest.mark.parametrize("method, gripper, item", [("centroid", "vacuum", BOX), ("cna", "vacuum", BOX),
                                                   ("cna", "pincher", BOX), ("haf", "pincher", BAR),
                                                   ("agile", "pincher", BAR)])
def test_obstacles_drop_every_grasp_whose_swept_tool_crosses_a_wall(method, gripper, item):
    free = graspkit.plan_grasps(item, method, gripper, rng=0)
    assert len(free), free.reason
    assert np.all((free.meta["p_success"] >= 0) & (free.meta["p_success"] <= 1))
    # a wall through the middle of the best grasp's tool, from 2 cm above the item up
    x = float(free.positions[0, 0]) + 0.01
    wall = _wall_above(x, float(item[:, 2].max()) + 0.02)
    g = graspkit.plan_grasps(item, method, gripper, rng=0, obstacles=wall)
    spec = get_gripper(gripper)
    if len(g):
        widths = None if spec.is_suction else np.minimum(g.widths, spec.max_opening)
        # a soft pinch keeps floor_clearance (3 mm) from the obstacles instead of the 5 mm margin
        sweep = SweepParams(margin=0.003) if g.info.get("soft") else None
        assert not swept_collisions(g.poses, spec, wall, widths=widths, params=sweep).hit.any()
        assert np.all((g.meta["p_success"] >= 0) & (g.meta["p_success"] <= 1))
    assert sum(g.info["dropped"].values()) >= 1  # the wall did cost grasps
    assert sum(g.info["dropped"].values()) <= g.info.get("pool", 1)


def test_agile_in_a_tote_returns_no_hand_whose_swept_tool_hits_the_walls():
    tote = _tote()
    item = BAR + [0.0, 0.0, 0.0]
    free = graspkit.plan_grasps(item, "agile", "pincher", rng=0)
    hits = swept_collisions(free.poses, get_gripper("pincher"), tote, widths=np.minimum(free.widths, 0.035)).hit
    assert hits.any()  # without the tote, some hands come in tilted through where the walls are
    g = graspkit.plan_grasps(item, "agile", "pincher", rng=0, obstacles=tote)
    assert g.info["dropped"]["fingers"] + g.info["dropped"]["body"] >= int(hits.sum()) - 1
    if len(g):
        assert not swept_collisions(g.poses, get_gripper("pincher"), tote, widths=np.minimum(g.widths, 0.035)).hit.any()


def test_cna_pincher_pinches_a_thin_soft_sheet_at_its_thicker_part_above_the_floor():
    gen = np.random.default_rng(4)
    xy = gen.uniform(-0.5, 0.5, (12000, 2)) * [0.24, 0.18]
    fold = np.abs(xy[:, 0] - 0.06) < 0.02  # a 4 cm wide fold, 2.5 cm high, 6 cm off the centre
    z = np.where(fold, 0.025, 0.003)  # the rest of the sheet is 3 mm thick, on a floor at z = 0
    sheet = np.column_stack([xy, z]) + gen.normal(0, 0.0005, (12000, 3))
    floor = np.column_stack([gen.uniform(-0.2, 0.2, (4000, 2)), np.zeros(4000)])
    g = graspkit.plan_grasps(sheet, "cna", "pincher", rng=0, obstacles=floor)
    assert len(g) and g.info["soft"] is True
    best = g[0]
    assert abs(best.position[0] - 0.06) < 0.02  # on the fold
    half = get_gripper("pincher").max_opening / 2
    tips = best.position[None] + np.array([[half], [-half]]) * best.closing
    assert np.all(tips[:, 2] >= 0.003 - 1e-9)  # the tips stay above the floor
    off = graspkit.plan_grasps(sheet, "cna", "pincher", rng=0, obstacles=floor, soft=False, rank="nominal")
    # the fixed 1 cm pinch of the thesis either hits the floor (dropped) or has less chance
    assert not len(off) or best.meta["p_success"] > off.meta["p_success"][0]


def test_robust_keywords_are_checked():
    with pytest.raises(InvalidParameterError, match="rank"):
        graspkit.plan_grasps(BOX, "cna", rank="best")
    with pytest.raises(InvalidParameterError, match="imprecision"):
        graspkit.plan_grasps(BOX, "haf", "pincher", imprecision=(0.5, 2.0))
    with pytest.raises(InvalidParameterError, match="obstacles"):
        graspkit.plan_grasps(BOX, "agile", "pincher", obstacles=np.zeros((4, 2)))
    with pytest.raises(InvalidParameterError, match="mass"):
        graspkit.plan_grasps(BOX, "centroid", mass=-1.0)
    with pytest.raises(InvalidParameterError, match="soft"):
        graspkit.plan_grasps(BOX, "cna", "pincher", soft="yes")


def test_picker_prefers_the_pincher_on_a_porous_soft_looking_segment():
    from graspkit.strategy.features import softness
    from graspkit.strategy.picker import Picker

    gen = np.random.default_rng(8)
    xy = gen.uniform(-0.5, 0.5, (15000, 2)) * [0.2, 0.16]
    holes = (np.floor(xy[:, 0] / 0.03) + np.floor(xy[:, 1] / 0.03)) % 2 == 0  # a coarse, wrinkled mesh bag
    xy = xy[~holes]
    z = 0.03 + 0.006 * np.sin(xy[:, 0] * 55) * np.cos(xy[:, 1] * 45)
    bag = np.column_stack([xy, z]) + gen.normal(0, 0.0008, (len(xy), 3))
    score, feats = softness(bag)
    assert score > 0.5 and feats["hole_fraction"] > 0.15
    rigid, _ = softness(BOX)
    assert rigid < 0.2
    plan = Picker(rng=0).plan(bag)
    assert plan.ok and plan.strategy.gripper == "pincher" and plan.softness == pytest.approx(score)
    assert plan.fallback and plan.fallback[0].gripper == "vacuum"


def test_picker_sends_a_rigid_hand_weight_to_the_vacuum_although_a_soft_pinch_would_claim_more():
    from graspkit.evaluate.trials import frame_obstacles
    from graspkit.robust import RobustParams
    from graspkit.scene import make_scene, render, segment
    from graspkit.strategy.picker import Picker

    scene = make_scene(["hand_weight"], rng=1)
    frame = render(scene, rng=2)
    seg = segment(frame, scene.items[0].label, rng=3)
    obs = frame_obstacles(frame, seg)
    soft = graspkit.plan_grasps(seg, "cna", "pincher", rng=0, obstacles=obs, soft=True)
    pinch = graspkit.plan_grasps(seg, "cna", "pincher", rng=0, obstacles=obs)
    suction = graspkit.plan_grasps(seg, "cna", "vacuum", rng=0, obstacles=obs)
    assert len(soft) and len(pinch) and len(suction)
    # judged as soft, the pinch finds a spot to sink into more surely than the cup finds a seal
    # (the weight is rigid: the fingers would land on it) ...
    assert soft.meta["p_success"][0] > suction.meta["p_success"][0] + 0.05
    # ... but by default a segment that does not look soft is soft only with the catalog's chance
    assert pinch.meta["p_success"][0] < suction.meta["p_success"][0]
    plan = Picker(rng=0).plan(seg, obstacles=obs)
    assert plan.softness < RobustParams().soft_share and plan.strategy.gripper == "vacuum"
    assert plan.fallback and plan.fallback[0].gripper == "pincher"


def test_the_suction_seal_chance_follows_the_chance_that_the_item_is_soft():
    from graspkit.robust import RobustParams, p_success

    poses = graspkit.plan_grasps(BOX, "cna", "vacuum", rng=0).poses[:3]
    got = {s: p_success(poses, BOX, "vacuum", soft=s, rng=0)["p_success"] for s in (None, 0.0, 0.25, 1.0)}
    rp = RobustParams()
    assert (got[0.0] > 0).all()
    np.testing.assert_allclose(got[1.0], got[0.0] * (1 - rp.porous_if_soft) / (1 - rp.porous_if_rigid))
    np.testing.assert_allclose(got[None], got[0.25])  # unknown: the catalog's share of soft items
    np.testing.assert_allclose(got[None], got[0.0] * (1 - 0.125) / (1 - rp.porous_if_rigid))
