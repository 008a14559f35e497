"""Swept-tool collisions: a synthetic wall checked against a closed-form brute force, the body, the exemptions."""

import numpy as np
import pytest

from graspkit.collision import (BODY, CUP, FINGERS, FREE, WALL, ObstacleIndex, SweepParams, Walls, swept_collisions)
from graspkit.errors import InvalidParameterError
from graspkit.grippers import GRIPPERS, PINCHER, VACUUM, WIDE_PARALLEL, GripperSpec
from graspkit.transforms import frame_from_approach, pose_from_rt

DOWN = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # z = -z_world (top-down), x = x_world


def _boxes_and_cylinders(g: GripperSpec, p: SweepParams, half_w: float, lip_band: bool):
    """The swept parts in the tool frame, grown by the margin: boxes as 8 corners, cylinders as (z0, z1, r)."""
    D, m = p.approach_distance, p.margin
    boxes, cyls = [], []
    head = g.head_length
    if g.is_suction:
        cyls.append((-head - D - m, -p.contact_tolerance if lip_band else 0.0, g.cup_radius + m))
    else:
        for s in (1.0, -1.0):
            x = sorted([s * half_w, s * (half_w + g.finger_thickness + m)])
            boxes.append((x, [-g.finger_depth / 2 - m, g.finger_depth / 2 + m], [-head - D - m, m]))
    if g.palm_length:
        boxes.append(([-g.palm_width / 2 - m, g.palm_width / 2 + m], [-g.palm_depth / 2 - m, g.palm_depth / 2 + m],
                      [-head - g.palm_length - D - m, -head + m]))
    if g.wrist_length:
        zb = -head - g.palm_length
        cyls.append((zb - g.wrist_length - D - m, zb + m, g.wrist_radius + m))
    return boxes, cyls


def _max_along(pose: np.ndarray, g: GripperSpec, p: SweepParams, n: np.ndarray, half_w: float,
               lip_band: bool = False) -> float:
    """Closed form: the largest n . x over the grown swept tool (convex parts: corners and rims)."""
    R, t = pose[:3, :3], pose[:3, 3]
    nl = R.T @ n
    boxes, cyls = _boxes_and_cylinders(g, p, half_w, lip_band)
    best = -np.inf
    for bx, by, bz in boxes:
        corners = np.array(np.meshgrid(bx, by, bz, indexing="ij")).reshape(3, -1).T
        best = max(best, float((corners @ nl).max()))
    for z0, z1, r in cyls:
        best = max(best, float(max(z0 * nl[2], z1 * nl[2]) + r * np.hypot(nl[0], nl[1])))
    return best + float(n @ t)


def _random_poses(rng, m, centre, spread):
    app = rng.normal(size=(m, 3))
    app /= np.linalg.norm(app, axis=1, keepdims=True)
    hint = rng.normal(size=(m, 3))
    R = frame_from_approach(app, hint)
    return pose_from_rt(R, centre + rng.uniform(-spread, spread, (m, 3)))


@pytest.mark.parametrize("gripper", [WIDE_PARALLEL, PINCHER, VACUUM])
def test_synthetic_wall_matches_brute_force(gripper):
    rng = np.random.default_rng(3)
    params = SweepParams()
    poses = _random_poses(rng, 300, np.array([0.0, 0.0, 0.0]), 0.3)
    wall_x = 0.05  # the wall is the plane x = 0.05, free side x < 0.05
    n = np.array([1.0, 0.0, 0.0])
    half = gripper.max_opening / 2
    depth = np.array([_max_along(P, gripper, params, n, half) for P in poses]) - wall_x
    # the wall as dense observed points (3 mm grid over a patch much larger than the tool's reach)
    g1, g2 = np.meshgrid(np.arange(-1.2, 1.2, 0.003), np.arange(-1.2, 1.2, 0.003), indexing="ij")
    wall_pts = np.stack([np.full(g1.size, wall_x), g1.ravel(), g2.ravel()], axis=-1)
    by_points = swept_collisions(poses, gripper, wall_pts, params=params)
    # points less than contact_tolerance behind a cup's lip are its contact surface, not a collision
    depth_pts = np.array([_max_along(P, gripper, params, n, half, lip_band=True) for P in poses]) - wall_x
    by_plane = swept_collisions(poses, gripper, None, walls=Walls.from_planes([[-1.0, 0.0, 0.0, wall_x]]),
                                params=params)
    clear_cut = np.abs(depth) > 0.004  # grazing poses (within a grid step) are left out
    assert clear_cut.sum() > 200
    expected = depth > 0
    assert expected[clear_cut].any() and (~expected[clear_cut]).any()
    # points on the plane are hit when the tool straddles it (a tool wholly beyond a wall of points is free)
    low = wall_x + np.array([_max_along(P, gripper, params, -n, half, lip_band=True) for P in poses])
    cut_pts = (np.abs(depth_pts) > 0.004) & (np.abs(low) > 0.004)
    straddles = (depth_pts > 0) & (low > 0)
    assert straddles[cut_pts].sum() > 20
    np.testing.assert_array_equal(by_points.hit[cut_pts], straddles[cut_pts])
    np.testing.assert_array_equal(by_plane.hit[clear_cut], expected[clear_cut])
    assert set(np.unique(by_plane.reason[by_plane.hit])) == {WALL}


def test_block_size_and_cell_do_not_change_the_result():
    rng = np.random.default_rng(5)
    obs = rng.uniform([-0.3, -0.2, 0.0], [0.3, 0.2, 0.2], (5000, 3))
    poses = _random_poses(rng, 120, np.array([0.0, 0.0, 0.1]), 0.1)
    ref = swept_collisions(poses, WIDE_PARALLEL, obs)
    for block, cell in ((7, 0.01), (500, 0.05)):
        other = swept_collisions(poses, WIDE_PARALLEL, ObstacleIndex(obs, cell), block=block)
        np.testing.assert_array_equal(other.reason, ref.reason)
    assert 0 < ref.hit.sum() < len(ref.hit)


def test_palm_and_wrist_hit_a_wall_on_a_side_approach():
    # wide gripper approaching horizontally (+y) along a wall at x = wall_x; closing axis vertical
    R = np.column_stack([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # x = up, y = +x_world, z = +y
    pose = pose_from_rt(R, [0.0, 0.0, 0.05])[None]
    # fingers reach 1.5 cm towards the wall (half depth + margin), the palm 3.5 cm, the wrist 4.5 cm
    for wall_x, expected in ((0.012, FINGERS), (0.03, BODY), (0.043, BODY), (0.05, FREE)):
        wall = Walls.from_planes([[-1.0, 0.0, 0.0, wall_x]])
        res = swept_collisions(pose, WIDE_PARALLEL, None, walls=wall)
        assert bool(res.hit[0]) == (expected != FREE), wall_x
        pts = np.stack(np.meshgrid([wall_x], np.arange(-0.6, 0.3, 0.003), np.arange(-0.2, 0.3, 0.003),
                                   indexing="ij"), axis=-1).reshape(-1, 3)
        by_pts = swept_collisions(pose, WIDE_PARALLEL, pts)
        assert by_pts.reason[0] == expected, wall_x
    # the Pincher's thin fingers pass where the wide gripper's wrist does not
    assert not swept_collisions(pose, PINCHER.with_(wrist_radius=0.0, wrist_length=0.0, palm_length=0.0,
                                                   palm_width=0.0, palm_depth=0.0), pts).hit[0]


def test_closing_region_and_contact_surface_are_not_collisions():
    pose = pose_from_rt(DOWN, [0.0, 0.0, 0.05])[None]
    rng = np.random.default_rng(0)
    # a 2 cm block between the open Pincher's fingers, from 4 cm below the tips' height to 3 cm above
    block = rng.uniform([-0.01, -0.02, 0.01], [0.01, 0.02, 0.08], (2000, 3))
    assert not swept_collisions(pose, PINCHER, block).hit[0]
    wide_block = rng.uniform([-0.02, -0.02, 0.01], [0.02, 0.02, 0.08], (2000, 3))  # wider than 3.5 cm
    res = swept_collisions(pose, PINCHER, wide_block)
    assert res.reason[0] == FINGERS
    # a narrower opening makes the same 2 cm block collide
    assert swept_collisions(pose, PINCHER, block, widths=[0.015]).reason[0] == FINGERS
    # the floor 3 mm under the fingertips is within the 5 mm margin, 8 mm is not
    floor = np.stack(np.meshgrid(np.arange(-0.1, 0.1, 0.004), np.arange(-0.1, 0.1, 0.004), [0.0], indexing="ij"),
                     -1).reshape(-1, 3)
    assert swept_collisions(pose_from_rt(DOWN, [0, 0, 0.003])[None], PINCHER, floor).reason[0] == FINGERS
    assert not swept_collisions(pose_from_rt(DOWN, [0, 0, 0.008])[None], PINCHER, floor).hit[0]
    # suction: the face under the lip is the contact; a knob 2 cm up inside the cup is not
    face = floor + [0.0, 0.0, 0.05]
    assert not swept_collisions(pose, VACUUM, face).hit[0]
    knob = np.array([[0.005, 0.0, 0.07]])
    assert swept_collisions(pose, VACUUM, np.r_[face, knob]).reason[0] == CUP


def test_tote_box_walls_and_rim():
    tote = Walls.box(np.eye(4), (0.6, 0.4, 0.2))
    down_centre = pose_from_rt(DOWN, [0.0, 0.0, 0.05])
    near_wall = pose_from_rt(DOWN, [0.285, 0.0, 0.05])  # the fingers' outer face 4 mm from the wall
    above_rim = pose_from_rt(DOWN, [0.35, 0.0, 0.45])  # outside the footprint, but above the rim
    res = swept_collisions(np.stack([down_centre, near_wall, above_rim]), PINCHER, None, walls=tote)
    np.testing.assert_array_equal(res.reason, [FREE, WALL, FREE])
    assert res.counts() == {"wall": 1}


def test_gripper_body_fields_and_validation():
    assert WIDE_PARALLEL.palm_width == 0.11 and WIDE_PARALLEL.palm_depth == 0.06 and WIDE_PARALLEL.palm_length == 0.08
    assert WIDE_PARALLEL.wrist_radius == 0.04 and WIDE_PARALLEL.wrist_length == 0.30
    assert PINCHER.finger_length == 0.35 and PINCHER.tool_length == 0.35
    assert VACUUM.tool_length == pytest.approx(VACUUM.cup_length + VACUUM.wrist_length)  # the 30 cm tool
    for g in GRIPPERS.values():
        assert g.body_length >= g.head_length > 0
    with pytest.raises(InvalidParameterError, match="palm_width"):
        WIDE_PARALLEL.with_(palm_width=0.0)
    with pytest.raises(InvalidParameterError, match="wrist_radius"):
        WIDE_PARALLEL.with_(wrist_radius=-0.01)
    with pytest.raises(InvalidParameterError, match="wrist needs"):
        WIDE_PARALLEL.with_(wrist_radius=0.0)
    with pytest.raises(InvalidParameterError, match="widths"):
        swept_collisions(np.eye(4)[None], PINCHER, np.zeros((1, 3)), widths=[0.2])
    with pytest.raises(InvalidParameterError, match="margin"):
        SweepParams(margin=-1.0)
    with pytest.raises(InvalidParameterError, match="box size"):
        Walls.box(np.eye(4), (0.6, 0.0, 0.2))
    empty = swept_collisions(np.zeros((0, 4, 4)), PINCHER, np.zeros((3, 3)))
    assert empty.hit.shape == (0,)
