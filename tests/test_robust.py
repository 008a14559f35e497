"""Robust grasp quality: seeded synthetic geometry with known answers."""

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.grasp import Grasps
from graspkit.grippers import PINCHER, VACUUM
from graspkit.robust import (RobustParams, estimate_mass, p_success, perturbations, rank_robust, soft_pinch,
                             soft_pinch_success)
from graspkit.transforms import pose_from_rt

TIGHT = 1.0 - RobustParams().porous_chance(RobustParams().soft_share)  # suction's chance of a porous surface (prior)
DOWN = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # top-down: z = -z_world


def top_face(rng, sx, sy, height, n=20000, centre=(0.0, 0.0)):
    """The visible top of a box resting on z = 0, with its four sides (sparser)."""
    top = np.c_[rng.uniform(-sx / 2, sx / 2, n), rng.uniform(-sy / 2, sy / 2, n), np.full(n, height)]
    k = n // 8
    sides = np.concatenate([
        np.c_[np.full(k, s * sx / 2), rng.uniform(-sy / 2, sy / 2, k), rng.uniform(0, height, k)] for s in (-1, 1)
    ] + [np.c_[rng.uniform(-sx / 2, sx / 2, k), np.full(k, s * sy / 2), rng.uniform(0, height, k)] for s in (-1, 1)])
    return np.concatenate([top, sides]) + [centre[0], centre[1], 0.0]


def down_at(x, y, z):
    return pose_from_rt(DOWN, [x, y, z])


def test_perturbations_are_seeded_antithetic_and_scale():
    dp, dR = perturbations((0.01, 2.0), 16, rng=7)
    dp2, dR2 = perturbations((0.01, 2.0), 16, rng=7)
    np.testing.assert_array_equal(dp, dp2)
    np.testing.assert_array_equal(dR, dR2)
    np.testing.assert_allclose(dp[:8], -dp[8:])
    np.testing.assert_allclose(dR[:8] @ dR[8:], np.broadcast_to(np.eye(3), (8, 3, 3)), atol=1e-12)
    big, _ = perturbations((0.02, 2.0), 16, rng=7)
    np.testing.assert_allclose(big, 2 * dp)
    zero, dR0 = perturbations((0.0, 0.0), 4, rng=1)
    assert not zero.any() and np.allclose(dR0, np.eye(3))
    with pytest.raises(InvalidParameterError, match="imprecision"):
        perturbations((0.01,), 16)
    with pytest.raises(InvalidParameterError, match="imprecision"):
        perturbations((0.5, 2.0), 16)
    with pytest.raises(InvalidParameterError, match="samples"):
        perturbations((0.01, 2.0), 0)


def test_suction_p_success_in_unit_interval_and_monotone_in_imprecision():
    rng = np.random.default_rng(0)
    pts = top_face(rng, 0.06, 0.06, 0.04)
    poses = np.stack([down_at(0.0, 0.0, 0.04), down_at(0.012, 0.0, 0.04)])
    levels = [(0.0, 0.0), (0.004, 1.0), (0.008, 2.0), (0.012, 3.0), (0.02, 5.0), (0.03, 8.0)]
    ps = np.array([p_success(poses, pts, VACUUM, imprecision=imp, samples=32, rng=3)["p_success"] for imp in levels])
    assert ((ps >= 0) & (ps <= 1)).all()
    assert (np.diff(ps, axis=0) <= 1e-12).all(), ps
    assert ps[0, 0] == pytest.approx(TIGHT, abs=1e-4) and ps[-1, 0] < 0.7 * TIGHT and ps[-1, 1] < ps[0, 1]


def test_suction_centre_of_large_face_beats_edge_of_small_face():
    rng = np.random.default_rng(1)
    large = top_face(rng, 0.20, 0.15, 0.05)
    small = top_face(rng, 0.04, 0.04, 0.05)
    p_large = p_success(down_at(0.0, 0.0, 0.05)[None], large, VACUUM, rng=0)
    p_edge = p_success(down_at(0.014, 0.0, 0.05)[None], small, VACUUM, rng=0)
    assert p_large["p_success"][0] > 0.7 * TIGHT  # the mass prior's tail: it may be heavier than it looks
    known = p_success(down_at(0.0, 0.0, 0.05)[None], large, VACUUM, rng=0, mass=0.3)["p_success"][0]
    assert known > 0.95 * TIGHT
    assert p_edge["p_success"][0] < p_large["p_success"][0] - 0.3
    assert p_success(down_at(0.014, 0.0, 0.05)[None], small, VACUUM, imprecision=(0, 0))["p_success"][0] == 0.0
    assert p_edge["overhang"][0] > p_large["overhang"][0]


def test_heavy_item_cup_far_from_centre_of_mass_scores_lower():
    rng = np.random.default_rng(2)
    pts = top_face(rng, 0.30, 0.08, 0.08)
    poses = np.stack([down_at(0.0, 0.0, 0.08), down_at(0.12, 0.0, 0.08)])
    heavy = p_success(poses, pts, VACUUM, mass=1.5, rng=0)
    light = p_success(poses, pts, VACUUM, mass=0.1, rng=0)
    assert heavy["p_success"][1] < heavy["p_success"][0] - 0.3
    assert heavy["wrench_use"][1] > heavy["wrench_use"][0]
    assert light["p_success"][1] > 0.9 * TIGHT  # the same seal holds a light item: it is the lever arm, not the seal


def test_estimated_mass_of_a_box_seen_from_above():
    rng = np.random.default_rng(3)
    pts = top_face(rng, 0.10, 0.10, 0.10)
    mass, com = estimate_mass(pts)
    assert mass == pytest.approx(1e-3 * RobustParams().density, rel=0.1)
    np.testing.assert_allclose(com, [0.0, 0.0, 0.05], atol=0.005)
    capped, _ = estimate_mass(top_face(rng, 0.5, 0.5, 0.5))
    assert capped == RobustParams().max_mass


def _box_between_fingers(rng, width, length=0.10, height=0.05, n=20000):
    top = np.c_[rng.uniform(-width / 2, width / 2, n), rng.uniform(-length / 2, length / 2, n), np.full(n, height)]
    sides = np.c_[np.repeat([-width / 2, width / 2], n // 2), rng.uniform(-length / 2, length / 2, n),
                  rng.uniform(0.0, height, n)]
    return np.concatenate([top, sides])


def test_two_finger_box_near_max_opening_scores_below_one_with_margin():
    rng = np.random.default_rng(4)
    pose = down_at(0.0, 0.0, 0.03)[None]  # tips 2 cm down the sides of a 5 cm tall box
    roomy = p_success(pose, _box_between_fingers(rng, 0.015), PINCHER, rng=0)
    tight = p_success(pose, _box_between_fingers(rng, 0.033), PINCHER, rng=0)
    assert 0.0 <= tight["p_success"][0] < roomy["p_success"][0] <= 1.0
    assert roomy["p_success"][0] > 0.5
    assert tight["clear"][0] < roomy["clear"][0]
    # at the nominal pose both hold: the difference is the margin for the arm's error
    for w in (0.015, 0.033):
        assert p_success(pose, _box_between_fingers(rng, w), PINCHER, imprecision=(0, 0))["p_success"][0] == 1.0


def test_two_finger_friction_cone_rejects_a_wedge():
    rng = np.random.default_rng(5)
    n = 20000
    # flanks leaning 40 deg off the closing line (beyond the 19 deg cone) between the fingertips
    z = rng.uniform(0.03, 0.045, n)
    y = rng.uniform(-0.05, 0.05, n)
    s = rng.choice([-1.0, 1.0], n)
    wedge = np.c_[s * (0.002 + (z - 0.03) * np.tan(np.radians(40.0))), y, z]
    straight = np.c_[s * 0.01, y, z]
    pose = down_at(0.0, 0.0, 0.03)[None]
    p_w = p_success(pose, wedge, PINCHER, imprecision=(0, 0))
    p_s = p_success(pose, straight, PINCHER, imprecision=(0, 0))
    assert p_s["p_success"][0] == 1.0 and p_w["p_success"][0] == 0.0
    assert p_w["contact_angle_deg"][0] > np.degrees(np.arctan(RobustParams().finger_friction))


def _cloth(rng, n=30000):
    """A 20 x 20 cm cloth, 4 mm thick on a floor at z = 0, with a 2.5 cm fold at x = +6 cm."""
    xy = rng.uniform(-0.1, 0.1, (n, 2))
    z = 0.004 + 0.021 * np.exp(-((xy[:, 0] - 0.06) ** 2 + xy[:, 1] ** 2) / 0.025 ** 2)
    return np.c_[xy, z]


def test_soft_pinch_chooses_the_thick_spot_and_keeps_the_tips_off_the_floor():
    rng = np.random.default_rng(6)
    cloth = _cloth(rng)
    best = soft_pinch(cloth, "pincher", floor_height=0.0, rng=0)
    assert np.hypot(best.positions[0, 0] - 0.06, best.positions[0, 1]) < 0.02
    assert best.thickness[0] > 0.015
    assert best.positions[0, 2] >= RobustParams().floor_clearance  # the tips stay above the floor
    assert 0.3 * best.thickness[0] < best.depth[0] < 0.8 * best.thickness[0]  # in the material, margin both ways
    assert best.p_success[0] > 0.5 and (np.diff(best.p_success) <= 1e-12).all()
    # the fixed 1 cm push-down on the thin part goes through the 4 mm cloth into the floor
    dp, dR = perturbations((0.01, 2.0), 16, rng=0)
    thin_fixed = down_at(-0.05, 0.0, 0.004 - 0.01)[None]
    thick_best = pose_from_rt(DOWN, best.positions[0])[None]
    p_fixed = soft_pinch_success(thin_fixed, cloth, PINCHER, dp=dp, dR=dR, floor_height=0.0).mean()
    p_best = soft_pinch_success(thick_best, cloth, PINCHER, dp=dp, dR=dR, floor_height=0.0).mean()
    assert p_fixed == 0.0 and p_best == pytest.approx(best.p_success[0])


def test_rank_robust_drops_wall_hits_sorts_and_keeps_nominal_order_on_request():
    rng = np.random.default_rng(7)
    pts = top_face(rng, 0.20, 0.15, 0.05)
    xs = np.array([-0.09, 0.0, 0.05, 0.096, -0.02])
    poses = np.stack([down_at(x, 0.0, 0.05) for x in xs])
    grasps = Grasps(poses, scores=[5.0, 1.0, 2.0, 4.0, 1.0], method="cna", gripper="vacuum")
    # a wall of observed points at x = -0.1: the cup at x = -0.09 (1.75 cm radius) crosses it
    gy, gz = np.meshgrid(np.arange(-0.2, 0.2, 0.004), np.arange(0.0, 0.6, 0.004), indexing="ij")
    wall = np.c_[np.full(gy.size, -0.1), gy.ravel(), gz.ravel()]
    ranked = rank_robust(grasps, pts, obstacles=wall, rng=0)
    assert len(ranked) == 4 and ranked.info["dropped"]["cup"] == 1 and sum(ranked.info["dropped"].values()) == 1
    assert not np.isclose(ranked.positions[:, 0], -0.09).any()
    p = ranked.meta["p_success"]
    assert (np.diff(np.round(p, 3)) <= 0).all() and ((p >= 0) & (p <= 1)).all()
    ties = np.round(p, 3) == np.round(p[0], 3)
    assert (np.diff(ranked.scores[ties]) <= 0).all()  # equal chances: the planner's score decides
    nominal = rank_robust(grasps, pts, obstacles=wall, rng=0, rank="nominal")
    np.testing.assert_array_equal(nominal.scores, [1.0, 2.0, 4.0, 1.0])
    again = rank_robust(grasps, pts, obstacles=wall, rng=0)
    np.testing.assert_array_equal(again.meta["p_success"], ranked.meta["p_success"])
    blocked = rank_robust(grasps, pts, obstacles=np.c_[xs, np.zeros(5), np.full(5, 0.2)], rng=0)
    assert len(blocked) == 0 and "swept tool" in blocked.reason and blocked.info["dropped"]["body"] + \
        blocked.info["dropped"]["cup"] == 5
    with pytest.raises(InvalidParameterError, match="rank"):
        rank_robust(grasps, pts, rank="best")
    with pytest.raises(InvalidParameterError, match="mass"):
        p_success(poses, pts, VACUUM, mass=-1.0)
    with pytest.raises(InvalidParameterError, match="RobustParams.density"):
        RobustParams(density=0.0)


def test_two_finger_clearance_matches_brute_force_sweep_of_every_perturbed_pose():
    """The prefiltered clearance (per-point displacement bounds, K poses on shared candidates) equals
    sweeping each of the M x K perturbed poses against every point, for the item and the obstacles."""
    from graspkit.cloud.filters import voxel_downsample
    from graspkit.collision import ObstacleIndex, swept_collisions
    from graspkit.robust.fingers import perturbed_poses

    rng = np.random.default_rng(3)
    n = 6000
    bar = np.c_[rng.uniform(-0.005, 0.005, n), rng.uniform(-0.1, 0.1, n), rng.uniform(0.0, 0.05, n)]
    # a post beside the bar, up to the palm and the wrist of tilted grasps
    post = np.c_[np.full(800, 0.06), rng.uniform(-0.02, 0.02, 800), rng.uniform(0.0, 0.6, 800)]
    M = 40
    _, tilt = perturbations((0.0, 6.0), M, rng=4)  # top-down grasps tilted by a few degrees
    poses = pose_from_rt(DOWN @ tilt, np.c_[rng.normal(0, 0.004, M), rng.uniform(-0.05, 0.05, M), np.full(M, 0.03)])
    widths = rng.uniform(0.028, PINCHER.max_opening, M)
    params = RobustParams()
    res = p_success(poses, bar, PINCHER, widths=widths, obstacles=post, imprecision=(0.01, 2.0), rng=5,
                    params=params)
    dp, dR = perturbations((0.01, 2.0), 16, rng=5)
    pert = perturbed_poses(poses, dp, dR)
    seg = voxel_downsample(bar, params.voxel)
    hit = np.zeros(M * 16, dtype=bool)
    for pts in (seg, post):
        hit |= swept_collisions(pert, PINCHER, ObstacleIndex(pts, 1.0), widths=np.repeat(widths, 16)).hit
    ref = (~hit).reshape(M, 16).mean(axis=1)
    assert 0.1 < ref.mean() < 0.9  # some poses collide, some clear
    np.testing.assert_array_equal(res["clear"], ref)


def test_suction_height_maps_do_not_depend_on_the_index_cells():
    """The cell prefilter (per-axis cell extents) covers the whole grid: the maps equal those of one cell
    holding every point."""
    from graspkit.collision import ObstacleIndex
    from graspkit.robust.suction import _height_maps

    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-0.1, 0.1, 4000), rng.uniform(-0.08, 0.08, 4000), rng.normal(0.03, 0.001, 4000)]
    _, tilt = perturbations((0.0, 20.0), 50, rng=1)  # tilted cups: the cells' extents along the tool axes
    poses = pose_from_rt(DOWN @ tilt, np.c_[rng.uniform(-0.08, 0.08, (50, 2)), np.full(50, 0.03)])
    ref = _height_maps(poses, ObstacleIndex(pts, 1.0), 0.0365, 0.004, 0.03)
    assert np.isfinite(ref).mean() > 0.5
    for cell in (0.005, 0.01, 0.02):
        np.testing.assert_array_equal(_height_maps(poses, ObstacleIndex(pts, cell), 0.0365, 0.004, 0.03), ref)


def test_unknown_mass_pays_for_the_chance_of_a_heavy_item_off_the_centre_of_mass():
    rng = np.random.default_rng(4)
    pts = top_face(rng, 0.30, 0.06, 0.03)  # looks light: 0.54 l x 250 kg/m^3 = 0.14 kg
    poses = np.stack([down_at(0.0, 0.0, 0.03), down_at(0.10, 0.0, 0.03)])
    light = p_success(poses, pts, VACUUM, mass=0.14, rng=0)["p_success"]
    prior = p_success(poses, pts, VACUUM, rng=0)["p_success"]
    assert light[1] > 0.9 * TIGHT  # the estimate alone: both hold
    assert prior[1] < prior[0] - 0.3  # the prior's heavy tail peels the far cup off
    assert prior[0] <= light[0] + 1e-9


def test_centre_of_mass_is_not_pulled_by_stray_border_points():
    rng = np.random.default_rng(5)
    pts = top_face(rng, 0.06, 0.06, 0.20, centre=(0.1, 0.0))  # a tall item
    stray = np.c_[rng.uniform(0.13, 0.20, 60), rng.uniform(-0.03, 0.03, 60), rng.uniform(0.05, 0.15, 60)]
    _, com = estimate_mass(np.concatenate([pts, stray]))
    assert abs(com[0] - 0.1) < 0.01 and abs(com[1]) < 0.003  # the solid's hull centroid: 2.6 cm off


def test_soft_share_mixes_the_pinch_and_the_rigid_models():
    from graspkit.robust.options import soft_chance

    rng = np.random.default_rng(6)
    cloth = np.c_[rng.uniform(-0.1, 0.1, 8000), rng.uniform(-0.1, 0.1, 8000), rng.uniform(0.0, 0.012, 8000)]
    poses = np.stack([down_at(0.0, 0.0, 0.004), down_at(0.03, 0.02, 0.006)])
    soft = p_success(poses, cloth, PINCHER, soft=True, rng=1)["p_success"]
    rigid = p_success(poses, cloth, PINCHER, soft=False, rng=1)["p_success"]
    mixed = p_success(poses, cloth, PINCHER, soft=0.25, rng=1)["p_success"]
    np.testing.assert_allclose(mixed, 0.25 * soft + 0.75 * rigid, atol=1e-12)
    assert soft.max() > 0.5
    with pytest.raises(InvalidParameterError, match="soft"):
        p_success(poses, cloth, PINCHER, soft=1.5)
    assert soft_chance(cloth) >= RobustParams().soft_share


def test_two_by_two_smallest_eigenvector_matches_lapack():
    from graspkit.robust.fingers import _smallest_eigvec2

    gen = np.random.default_rng(4)
    a = gen.normal(size=(400, 2, 2))
    a = a @ a.transpose(0, 2, 1)
    a[:2] = 0.0
    v = _smallest_eigvec2(a)
    _, w = np.linalg.eigh(a[2:])
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", v[2:], w[:, :, 0])), 1.0, atol=1e-9)
    np.testing.assert_allclose(v[:2], [[1.0, 0.0], [1.0, 0.0]])


def test_softness_memo_returns_the_same_score_and_a_copy_of_the_features():
    from graspkit.robust import softness as S

    gen = np.random.default_rng(5)
    pts = np.column_stack([gen.uniform(0, 0.1, (800, 2)), gen.normal(0.02, 0.002, 800)])
    first = S.softness(pts)
    again = S.softness(pts.copy())
    assert again == first
    again[1]["roughness"] = -1.0  # the caller's dict is its own
    assert S.softness(pts)[1]["roughness"] == first[1]["roughness"]
    assert S.softness(pts, rng=1)[0] == S._softness(pts, np.array([0.0, 0.0, 1.0]), 1)[0]
