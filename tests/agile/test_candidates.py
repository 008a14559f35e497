"""Hand candidates: geometry, collisions and closing regions on known shapes."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.agile.antipodal import FULL_ANTIPODAL, antipodal_labels
from graspkit.agile.candidates import generate_hands, hand_geometry, hand_orientations
from graspkit.agile.frames import taubin_frames
from graspkit.agile.params import AntipodalParams, CandidateParams
from graspkit.errors import InvalidParameterError
from graspkit.grippers import AGILE_HAND, PINCHER, VACUUM

from ._shapes import box_cloud, cylinder_cloud, points_in_hand


def _hands(pts, nrm, gripper, n=150, seed=0, **kw):
    g = np.random.default_rng(seed)
    idx = g.choice(len(pts), min(n, len(pts)), replace=False)
    frames = taubin_frames(pts, pts[idx], reference_normals=nrm[idx])
    return generate_hands(pts, frames, gripper, CandidateParams(**kw), normals=nrm), frames


def test_cylinder_hands_close_across_it(handle_cylinder) -> None:
    pts, nrm = handle_cylinder
    hands, _ = _hands(pts, nrm, PINCHER)
    assert len(hands) > 50
    axis = np.array([0.0, 0.0, 1.0])
    assert np.median(np.abs(hands.axes @ axis)) > 0.97  # hand y along the cylinder
    assert np.all(np.abs(hands.closings @ axis) < 0.3)  # closing across it
    radial = np.hypot(hands.positions[:, 0], hands.positions[:, 1])
    assert np.all(radial < 0.01 + PINCHER.max_opening + 1e-9)
    np.testing.assert_allclose(np.median(hands.widths), 0.02, atol=0.006)
    # right-handed poses, z = x cross y
    r = hands.poses[:, :3, :3]
    np.testing.assert_allclose(np.einsum("mij,mik->mjk", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-9)


@pytest.mark.parametrize("gripper", [PINCHER, AGILE_HAND])
def test_hands_are_collision_free(handle_cylinder, gripper) -> None:
    pts, nrm = handle_cylinder
    hands, _ = _hands(pts, nrm, gripper, n=60)
    assert len(hands)
    inside = points_in_hand(hands.poses, pts, hands.geometry)
    assert inside.max() == 0
    assert np.all(hands.counts >= CandidateParams().min_closing_points)


def test_cylinder_hands_are_antipodal(handle_cylinder) -> None:
    pts, nrm = cylinder_cloud(0.01, 0.12, 0.0015)  # the whole surface, true normals
    hands, _ = _hands(pts, nrm, PINCHER, n=100)
    labels = antipodal_labels(hands, AntipodalParams())
    assert (labels == FULL_ANTIPODAL).mean() > 0.5
    across = np.abs(hands.closings @ np.array([0.0, 0, 1])) < 0.1
    assert (labels[across] == FULL_ANTIPODAL).mean() > 0.8


def test_box_faces_give_no_antipodal_pincher_hand() -> None:
    pts, nrm = box_cloud(0.10, 0.003)
    hands, frames = _hands(pts, nrm, PINCHER, n=300)
    # the search runs on the faces and finds hands (this seed: dozens), so the checks below bite
    assert frames.valid.sum() == 300 and len(hands) >= 10
    # fingers cannot straddle a 10 cm face: every hand sits on an edge or a corner...
    dist_to_edge = np.sort(np.abs(np.abs(hands.positions) - 0.05), axis=1)[:, 1]
    assert np.all(dist_to_edge < PINCHER.max_opening)
    # ... where the faces meet at 90 degrees and no friction cone of 20 degrees is met on both sides
    assert not np.any(antipodal_labels(hands) == FULL_ANTIPODAL)


def test_orientation_and_placement_counts() -> None:
    pts, nrm = cylinder_cloud(0.01, 0.1, 0.002)
    one, frames = _hands(pts, nrm, PINCHER, n=20, num_orientations=1, num_placements=1)
    many, _ = _hands(pts, nrm, PINCHER, n=20, num_orientations=8)
    assert len(one) <= frames.valid.sum()
    assert len(many) <= 8 * frames.valid.sum()
    assert len(many) > len(one)
    np.testing.assert_allclose(hand_orientations(4), [-np.pi / 2, -np.pi / 4, 0, np.pi / 4])


def test_custom_gripper_only_changes_the_geometry() -> None:
    pts, nrm = cylinder_cloud(0.01, 0.12, 0.002)  # all around: nothing to pinch but the whole
    assert len(_hands(pts, nrm, PINCHER, n=80)[0]) > 0
    narrow = PINCHER.with_(name="narrow", max_opening=0.015)
    hands, _ = _hands(pts, nrm, narrow, n=80)
    assert len(hands) == 0  # a 2 cm cylinder does not fit into 1.5 cm
    geo = hand_geometry(AGILE_HAND)
    assert geo.opening == AGILE_HAND.max_opening and geo.length == AGILE_HAND.finger_length


def test_suction_gripper_is_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="two-finger"):
        hand_geometry(VACUUM)
