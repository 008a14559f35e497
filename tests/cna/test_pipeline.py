"""Tests of graspkit/cna/pipeline.py on synthetic items with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from .conftest import sample_box, sample_cylinder, sample_rect
from hypothesis import given, settings
from hypothesis import strategies as st

import graspkit
from graspkit.cna import ShapeParams, ToteGeometry, plan_cna, run_cna
from graspkit.cna.pipeline import (
    comfortable_frames,
    extract_shape,
    near_centroid,
    remove_support,
    shape_centroid,
)
from graspkit.cna.stow import NORTH, PLANAR, SOUTH, wall_clearance
from graspkit.errors import EmptyCloudError, InvalidParameterError
from graspkit.transforms import matrix_from_quat_xyzw

UP = np.array([0.0, 0.0, 1.0])


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1, 1)))


def _check_frames(g):
    R = g.poses[:, :3, :3]
    assert np.allclose(np.swapaxes(R, 1, 2) @ R, np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(R), 1.0)


# -- the four synthetic cases of the issue -------------------------------------------------------
def test_book_flat_gives_a_vertical_grasp_near_the_face_centre(book):
    g = plan_cna(book, rng=0, rank="nominal")
    assert len(g) > 5 and g.method == "cna" and g.gripper == "vacuum"
    assert np.all(np.diff(g.scores) <= 0)  # best first by the planner's own score
    r = plan_cna(book, rng=0)  # the default: by p_success, best first
    assert np.all(np.diff(np.round(r.meta["p_success"], 3)) <= 0) and r.info["ranking"] == "robust"
    best = g[0]
    assert _angle_deg(best.approach, -UP) < 3
    assert np.linalg.norm(best.position[:2] - [0.10, 0.05]) < 0.02
    assert best.position[2] == pytest.approx(0.03, abs=0.003)
    # every grasp is on the top face, away from its edges, approaching down
    assert np.all(np.abs(g.positions[:, 2] - 0.03) < 0.003)
    assert np.all(np.abs(g.positions[:, 0] - 0.10) < 0.125 - 0.0175)
    assert np.all(_angle_deg(g.approaches, -UP) < 5)
    assert np.all(np.isnan(g.widths))
    assert g.info["shape"] == "plane"
    _check_frames(g)


def test_standing_can_gives_a_grasp_on_its_top():
    # the side (half visible) has more points than the lid: pick mode must still find the lid
    can = sample_cylinder((0.0, 0.0, 0.1), (0, 0, 1), 0.0385, 0.2, facing=(1, 0, 0), cap=True, rng=2)
    g = plan_cna(can, rng=0)
    assert len(g)
    best = g[0]
    assert best.position[2] == pytest.approx(0.2, abs=0.003)
    assert np.linalg.norm(best.position[:2]) < 0.02
    assert _angle_deg(best.approach, -UP) < 5


def test_can_lying_down_gives_a_grasp_on_the_crest_with_a_radial_normal():
    r = 0.0385
    axis = np.array([np.cos(0.4), np.sin(0.4), 0.0])
    can = sample_cylinder((0.05, -0.02, r), axis, r, 0.25, rng=3)
    res = run_cna(can, rng=0)
    g = res.grasps
    assert res.shape.kind == "cylinder"
    assert res.shape.model.radius == pytest.approx(r, abs=0.003)
    best = g[0]
    rel = best.position - np.array([0.05, -0.02, r])
    radial = rel - (rel @ axis) * axis
    assert np.linalg.norm(radial) == pytest.approx(r, abs=0.003)  # on the surface
    assert _angle_deg(radial / np.linalg.norm(radial), UP) < 10  # on the crest
    assert _angle_deg(best.meta["normal"], radial / np.linalg.norm(radial)) < 6  # normal radial
    assert _angle_deg(best.approach, -best.meta["normal"]) < 1e-6
    # plane-only extraction also finds the crest strip, but "auto" prefers the cylinder
    assert "auto_cost" in res.shape.info


def _book_against_south_wall(rng=4):
    """A book leaning on the south wall of a 60 x 40 x 20 cm tote: its face looks north, 55 deg up."""
    tilt = np.deg2rad(55)
    n = np.array([0.0, np.sin(tilt), np.cos(tilt)])
    return sample_rect((0.05, -0.13, 0.07), n, (1, 0, 0), (0.22, 0.15), rng=rng), n


def test_stow_next_to_a_wall_gives_a_tilted_grasp_away_from_the_wall():
    tote = ToteGeometry(origin=(0, 0, 0), size=(0.6, 0.4, 0.2))
    pts, n = _book_against_south_wall()
    g = plan_cna(pts, mode="stow", tote=tote, rng=0)
    assert len(g)
    best = g[0]
    assert best.meta["wall"] == SOUTH
    tilt = _angle_deg(-best.approach, UP)
    assert 15 <= tilt <= 75 + 1e-6
    assert best.approach[1] < 0  # heads for the south wall...
    body = best.position - 0.15 * best.approach
    assert body[1] > best.position[1]  # ...so the tool body leans away from it, into the tote
    assert wall_clearance(best.position[None], best.approach[None], UP, tote, 0.15)[0] >= 0.0175
    assert _angle_deg(best.approach, -n) <= 20 + 1e-6
    assert np.all(g.meta["wall"] == SOUTH)
    # pick mode cannot take that face (55 deg > max_tilt_deg = 45)
    assert len(plan_cna(pts, rng=0)) == 0


def test_stow_drops_a_tilted_grasp_whose_tool_would_pass_through_the_wall():
    tote = ToteGeometry(size=(0.6, 0.4, 0.2))
    tilt = np.deg2rad(45)
    n = np.array([0.0, -np.sin(tilt), np.cos(tilt)])  # the face looks south, at the wall 4 cm away
    near = sample_rect((0.0, -0.16, 0.06), n, (1, 0, 0), (0.15, 0.06), rng=5)
    g = plan_cna(near, mode="stow", tote=tote, rng=0)
    assert len(g) == 0 and "too close to a tote wall" in g.reason
    # the same face in the middle of the tote is fine (class W2, the approach heads north)
    g = plan_cna(near + [0.0, 0.16, 0.0], mode="stow", tote=tote, rng=0)
    assert len(g) and np.all(g.meta["wall"] == NORTH)
    # without a tote nothing is dropped
    assert len(plan_cna(near, mode="stow", rng=0))


def test_stow_planar_item_is_planar_and_vertical(book):
    g = plan_cna(book, mode="stow", tote=ToteGeometry(), rng=0)
    assert len(g) and np.all(g.meta["wall"] == PLANAR)
    assert _angle_deg(g[0].approach, -UP) < 3


def test_stow_without_snapping_approaches_along_the_normal():
    pts, n = _book_against_south_wall()
    g = plan_cna(pts, mode="stow", tote=ToteGeometry(size=(0.6, 0.4, 0.2)), snap_to_basis=False, rng=0)
    assert len(g) and _angle_deg(g[0].approach, -n) < 3


# -- grippers --------------------------------------------------------------------------------------
def test_pincher_pinches_a_cloth_at_its_centre_with_the_max_opening():
    gen = np.random.default_rng(6)
    xy = gen.uniform(-0.5, 0.5, (20000, 2)) * [0.3, 0.25]
    z = 0.01 + 0.004 * np.sin(xy[:, 0] * 40) * np.cos(xy[:, 1] * 30)  # a wrinkled face cloth
    cloth = np.column_stack([xy, z]) + gen.normal(0, 0.0008, (20000, 3))
    g = graspkit.plan_grasps(cloth, method="cna", gripper="pincher", rng=0, soft=False, rank="nominal")
    assert len(g) and g.gripper == "pincher" and g.info["soft"] is False
    assert np.all(g.widths == pytest.approx(graspkit.PINCHER.max_opening))
    assert np.linalg.norm(g[0].position[:2]) < 0.03
    assert _angle_deg(g[0].approach, -UP) < 25
    s = graspkit.plan_grasps(cloth, method="cna", gripper="pincher", rng=0)  # default: the soft pinch map
    assert s.info["soft"] is True and s.meta["p_success"][0] >= g.meta["p_success"][0]
    from graspkit.cna.params import DownsampleParams
    from graspkit.cna.pipeline import downsample

    floor = np.percentile(downsample(cloth, DownsampleParams())[:, 2], 1.0)  # CNA's support under the segment
    assert np.all(s.positions[:, 2] >= floor + 0.003 - 1e-9)  # tips 3 mm above the support


def test_vacuum_rejects_a_strip_narrower_than_the_cup():
    strip = sample_rect((0.0, 0.0, 0.02), UP, (1, 0, 0), (0.2, 0.02), rng=7)
    g = plan_cna(strip, relax_when_empty=False, rng=0)
    assert len(g) == 0 and "seal test" in g.reason
    # by default a best effort is returned, flagged as such
    g = plan_cna(strip, rng=0)
    assert len(g) and np.all(g.meta["tier"] == 2) and "seal test" in g.info["relaxed"]
    wide = sample_rect((0.0, 0.0, 0.02), UP, (1, 0, 0), (0.2, 0.06), rng=7)
    g = plan_cna(wide, rng=0)
    assert len(g) and np.all(g.meta["tier"] < 2) and "relaxed" not in g.info


def test_contacts_are_centred_on_a_narrow_face():
    bar = sample_rect((0.0, 0.0, 0.02), UP, (1, 0, 0), (0.2, 0.03), rng=15)  # 3 cm: 2.5 mm of play
    g = plan_cna(bar, rng=0)
    assert len(g) and np.all(g.meta["tier"] < 2)
    assert np.all(np.abs(g.positions[:, 1]) < 0.003)
    assert np.all(g.meta["edge_clearance"] < 0.0155 + 0.002)  # half the width, to the sector error


def test_vacuum_avoids_a_bump_at_the_centre():
    face = sample_rect((0.0, 0.0, 0.02), UP, (1, 0, 0), (0.2, 0.2), n=20000, rng=8)
    r = np.linalg.norm(face[:, :2], axis=1)
    bumped = face.copy()
    bumped[:, 2] += 0.012 * np.exp(-(r / 0.01) ** 2)  # a 1.2 cm knob (a label, a cap) at the centre
    g = plan_cna(bumped, rng=0)
    assert len(g)
    assert np.all(g.meta["patch_rms"] <= 0.0025)
    assert np.linalg.norm(g[0].position[:2]) > 0.015


# -- roll, scoring, results --------------------------------------------------------------------
def test_comfortable_roll_follows_the_reference(book):
    g = plan_cna(book, rng=0)
    assert np.all(g.closings[:, 0] > 0.99)  # default: tool x along the cloud's x
    g = plan_cna(book, roll_reference=(0, 1, 0), rng=0)
    assert np.all(g.closings[:, 1] > 0.99)
    g = plan_cna(book, roll_offset_deg=90, rng=0)
    assert np.all(g.closings[:, 1] < -0.99)  # x turned +90 deg about the downward tool z: -y


def test_comfortable_frames_handle_an_approach_along_the_reference():
    R = comfortable_frames(np.array([[1.0, 0, 0], [0, 0, -1.0]]), UP, np.array([1.0, 0, 0]))
    assert np.allclose(R[:, :, 2], [[1, 0, 0], [0, 0, -1]])
    assert np.allclose(np.swapaxes(R, 1, 2) @ R, np.eye(3))
    assert np.allclose(R[0, :, 0], [0, 1, 0])  # the reference turned 90 deg about up


def test_thesis_scoring_is_minus_eq_3_14(book):
    g = plan_cna(book, scoring="thesis", rng=0, rank="nominal")
    assert np.allclose(g.scores, g.meta["thesis_score"])
    assert np.all(np.diff(g.scores) <= 0)
    q = plan_cna(book, rng=0)
    assert np.all(q.scores <= q.meta["thesis_score"] + 1e-12)  # quality only adds penalties
    assert np.all((q.meta["seal_quality"] >= 0) & (q.meta["seal_quality"] <= 1))


def test_quality_scoring_prefers_the_centre_of_mass():
    # an L-shaped item: the thesis score centres on the grasps' mean, the CoM term on the item's
    a = sample_rect((0.0, 0.0, 0.02), UP, (1, 0, 0), (0.2, 0.06), n=12000, rng=9)
    b = sample_rect((0.07, 0.09, 0.02), UP, (1, 0, 0), (0.06, 0.12), n=7000, rng=10)
    pts = np.vstack([a, b])
    q = plan_cna(pts, max_centroid_distance=0.3, rng=0)
    com = np.asarray(q.info["center_of_mass"])  # the voxel grid's centroid: area-weighted
    assert np.linalg.norm(com - pts.mean(axis=0)) < 0.01
    lateral = np.linalg.norm(q.positions[:, :2] - com[:2], axis=1)
    assert lateral[0] <= np.median(lateral)
    assert q.meta["com_offset"] == pytest.approx(lateral, abs=2e-4)


def test_same_seed_same_grasps(book):
    a, b = plan_cna(book, rng=3), plan_cna(book, rng=3)
    assert np.array_equal(a.poses, b.poses) and np.array_equal(a.scores, b.scores)


def test_grasps_round_trip_through_json(book):
    g = plan_cna(book, rng=0)
    h = graspkit.Grasps.from_json(g.to_json())
    assert np.allclose(h.poses, g.poses) and np.allclose(h.meta["seal_quality"], g.meta["seal_quality"])


def test_max_grasps_and_info(book):
    g = plan_cna(book, max_grasps=4, rng=0)
    assert len(g) == 4
    assert g.info["n_points"] == len(book) and g.info["n_downsampled"] < len(book)
    assert set(g.info["timing_ms"]) >= {"downsample", "shape", "normals"}


# -- stages on their own ------------------------------------------------------------------------
def test_extract_shape_choices():
    flat = sample_rect((0, 0, 0.02), UP, (1, 0, 0), (0.2, 0.15), rng=11)
    fit, _ = extract_shape(flat, rng=0)
    assert fit.kind == "plane" and _angle_deg(fit.model.normal, UP) < 2
    can = sample_cylinder((0, 0, 0.04), (1, 0, 0), 0.04, 0.2, n=6000, rng=12)
    fit, _ = extract_shape(can, rng=0)
    assert fit.kind == "cylinder"
    fit, _ = extract_shape(can, params=ShapeParams(shape="plane"), rng=0)
    assert fit.kind == "plane"
    fit, _ = extract_shape(flat, params=ShapeParams(shape="cylinder"), rng=0)
    assert fit is None or fit.support < 0.5 * len(flat)


def test_centroid_of_a_cylinder_lies_on_its_visible_surface():
    can = sample_cylinder((0, 0, 0.04), (1, 0, 0), 0.04, 0.2, n=6000, rng=12, noise=0.0)
    fit, _ = extract_shape(can, rng=0)
    c = shape_centroid(can, fit)
    assert c == pytest.approx([0.0, 0.0, 0.08], abs=0.004)
    assert near_centroid(can, c, 0.01).any()


def _floor_ring(inner, outer, n, rng):
    """Points of the floor (z = 0) between two centred rectangles: the leakage around an item."""
    gen = np.random.default_rng(rng)
    p = gen.uniform(-0.5, 0.5, (4 * n, 2)) * outer
    inside = (np.abs(p[:, 0]) < inner[0] / 2) & (np.abs(p[:, 1]) < inner[1] / 2)
    p = p[~inside][:n]
    return np.column_stack([p, gen.normal(0, 0.0008, len(p))])


def test_floor_leaking_around_a_thin_item_is_not_grasped():
    # a DVD case standing on its edge: a 1.6 cm wide top strip 13.6 cm up, 2 cm of floor around it
    top = sample_rect((0.0, 0.0, 0.136), UP, (1, 0, 0), (0.19, 0.016), n=3000, rng=16)
    side = np.vstack([sample_rect((0.0, s * 0.008, 0.068), (0, s, 0), (1, 0, 0), (0.19, 0.136), n=3000, rng=17)
                      for s in (-1, 1)])
    ring = _floor_ring((0.19, 0.016), (0.23, 0.056), 4000, 18)
    seg = np.vstack([top, side, ring])
    keep = remove_support(seg, UP, threshold=0.005)
    assert not keep[-len(ring):].any() and keep[:len(top)].all()
    g = plan_cna(seg, rng=0)
    assert len(g) == 0 or np.all(g.positions[:, 2] > 0.1)
    assert len(plan_cna(seg, remove_floor=False, rng=0)) and plan_cna(seg, remove_floor=False, rng=0)[0].position[2] < 0.01


def test_an_items_own_low_face_is_kept():
    # a flat box with a wall leaking in above one side: the lowest layer is the box's top
    box = sample_rect((0.0, 0.0, 0.03), UP, (1, 0, 0), (0.2, 0.15), n=8000, rng=19)
    wall = sample_rect((0.0, 0.09, 0.1), (0, -1, 0), (1, 0, 0), (0.2, 0.12), n=6000, rng=20)
    keep = remove_support(np.vstack([box, wall]), UP, threshold=0.005)
    assert keep.all()


# -- no grasp, bad input ----------------------------------------------------------------------------
def test_a_vertical_wall_has_no_pick_grasp():
    wall = sample_rect((0, 0, 0.1), (1, 0, 0), (0, 1, 0), (0.2, 0.2), rng=13)
    g = plan_cna(wall, rng=0)
    assert len(g) == 0 and "max_tilt_deg" in g.reason


def test_too_few_points_is_an_empty_result():
    g = plan_cna(np.array([[0.0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]]), rng=0)
    assert len(g) == 0 and g.reason


def test_collinear_points_do_not_crash():
    line = np.column_stack([np.linspace(0, 0.2, 500), np.zeros(500), np.zeros(500)])
    g = plan_cna(line, rng=0)
    assert len(g) == 0 and g.reason


def test_bad_input_raises_typed_errors():
    with pytest.raises(EmptyCloudError):
        plan_cna(np.full((10, 3), np.nan))
    with pytest.raises(InvalidParameterError, match="unknown CNA parameter"):
        plan_cna(np.zeros((10, 3)), leafsize=0.01)


# -- equivariance -----------------------------------------------------------------------------------
_SMALL_BOOK = sample_box((0.02, -0.01, 0.015), (0.16, 0.12, 0.03), n=1500, rng=14, sides=False)


@settings(max_examples=6, deadline=None)
@given(q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.2),
       t=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_grasps_are_equivariant_under_rigid_transforms(q, t):
    """Pick mode, up and the roll reference transformed with the cloud: the same grasps, moved.

    Voxel grids are tied to the frame's axes, so this exact check turns them off.
    """
    R = matrix_from_quat_xyzw(np.asarray(q))
    t = np.asarray(t)
    kw = dict(leaf_size=0.0, candidate_spacing=0.0, rng=5, rank="nominal")
    a = plan_cna(_SMALL_BOOK, up=UP, roll_reference=(1, 0, 0), **kw)
    b = plan_cna(_SMALL_BOOK @ R.T + t, up=R @ UP, roll_reference=tuple(R @ [1.0, 0, 0]), **kw)
    assert len(a) == len(b) > 0
    assert np.allclose(b.positions, a.positions @ R.T + t, atol=1e-6)
    assert np.allclose(b.poses[:, :3, :3], R @ a.poses[:, :3, :3], atol=1e-6)
    assert np.allclose(b.scores, a.scores, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_best_grasp_is_nearly_equivariant_with_the_voxel_grid(book, seed):
    gen = np.random.default_rng(seed)
    q = gen.normal(size=4)
    R = matrix_from_quat_xyzw(q / np.linalg.norm(q))
    t = gen.uniform(-0.3, 0.3, 3)
    a = plan_cna(book, rng=0)[0]
    b = plan_cna(book @ R.T + t, up=R @ UP, roll_reference=tuple(R @ [1.0, 0, 0]), rng=0)[0]
    assert np.linalg.norm(b.position - (R @ a.position + t)) < 0.012
    assert _angle_deg(b.approach, R @ a.approach) < 4


def test_known_floor_is_removed_even_on_one_side_only():
    top = sample_rect((0.0, 0.0, 0.136), UP, (1, 0, 0), (0.19, 0.016), n=3000, rng=21)
    side = sample_rect((0.0, -0.008, 0.068), (0, -1, 0), (1, 0, 0), (0.19, 0.136), n=3000, rng=22)
    floor = sample_rect((0.0, -0.02, 0.0), UP, (1, 0, 0), (0.23, 0.024), n=2000, rng=23)  # one side only
    seg = np.vstack([top, side, floor])
    assert remove_support(seg, UP, threshold=0.005).all()  # not a ring: kept without a known floor
    keep = remove_support(seg, UP, threshold=0.005, floor_height=0.0)
    assert not keep[-len(floor):].any() and keep[: len(top)].all()


def test_linear_cylinder_refit():
    from graspkit.cna.pipeline import refit_cylinder

    gen = np.random.default_rng(24)
    axis = np.array([0.3, 0.9, 0.2]) / np.linalg.norm([0.3, 0.9, 0.2])
    e1 = np.cross(axis, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    th, t = gen.uniform(0, np.pi, 800), gen.uniform(-0.1, 0.1, 800)
    radial = np.outer(np.cos(th), e1) + np.outer(np.sin(th), e2)
    pts = np.array([0.1, -0.2, 0.3]) + 0.03 * radial + np.outer(t, axis)
    cyl = refit_cylinder(pts, radial)
    assert cyl.radius == pytest.approx(0.03, abs=1e-6)
    assert abs(cyl.axis @ axis) == pytest.approx(1.0, abs=1e-9)
    rel = cyl.point_on_axis - [0.1, -0.2, 0.3]
    assert np.linalg.norm(rel - (rel @ axis) * axis) < 1e-6
    assert refit_cylinder(pts[:3], radial[:3]) is None
