"""The vacuum outcome model: the cup's sample layout and batched judging."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspkit.evaluate import reasons as R
from graspkit.evaluate.outcome import OutcomeParams
from graspkit.evaluate.suction import evaluate_suction, lip_samples
from graspkit.evaluate.world import make_world
from graspkit.grippers import VACUUM
from graspkit.transforms import frame_from_approach, pose_from_rt


def test_lip_cells_cover_the_ring_between_hole_and_rim():
    params = OutcomeParams()
    ring, disc, theta, dr = lip_samples(VACUUM, params)
    r_hole, r_out = VACUUM.cup_inner_diameter / 2, VACUUM.cup_outer_diameter / 2
    radii = np.linalg.norm(ring, axis=-1)
    assert ring.shape == (params.cup_directions, params.cup_radial_cells, 2)
    assert radii.min() == pytest.approx(r_hole + dr / 2) and radii.max() == pytest.approx(r_out - dr / 2)
    assert dr * params.cup_radial_cells == pytest.approx(r_out - r_hole)
    assert np.all(np.diff(theta) > 0) and theta[-1] < 2 * np.pi
    assert np.linalg.norm(disc, axis=-1).max() < r_hole  # the hole samples stay inside the hole


def _down(x: float, y: float, z: float) -> np.ndarray:
    return pose_from_rt(frame_from_approach(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])),
                        np.array([x, y, z]))


def test_centre_holds_edge_fails_and_batches_match_singles():
    book = trimesh.creation.box((0.20, 0.25, 0.02))
    book.apply_translation((0.0, 0.0, 0.01))
    world = make_world(book, mass=0.5)
    poses = np.stack([_down(0.0, 0.0, 0.02), _down(0.10, 0.0, 0.02), _down(0.5, 0.5, 0.02)])
    code, metrics = evaluate_suction(world, poses, VACUUM, OutcomeParams())
    assert code[0] == R.OK and metrics["tilt_deg"][0] < 1.0
    assert code[1] != R.OK and code[2] != R.OK
    assert metrics["seal_area_cm2"][0] > metrics["seal_area_cm2"][1]
    for i in range(3):
        c1, m1 = evaluate_suction(world, poses[i:i + 1], VACUUM, OutcomeParams())
        assert c1[0] == code[i]
        np.testing.assert_allclose(m1["seal_area_cm2"], metrics["seal_area_cm2"][i:i + 1], equal_nan=True)


def test_a_heavier_item_leaves_less_margin():
    book = trimesh.creation.box((0.20, 0.25, 0.02))
    book.apply_translation((0.0, 0.0, 0.01))
    pose = _down(0.0, 0.0, 0.02)[None]
    _, light = evaluate_suction(make_world(book, mass=0.3), pose, VACUUM, OutcomeParams())
    _, heavy = evaluate_suction(make_world(book, mass=1.5), pose, VACUUM, OutcomeParams())
    assert heavy["margin"][0] < light["margin"][0]
    assert heavy["pull_n"][0] > light["pull_n"][0]
