"""The parallel-finger outcome model: the hand's sample layout and batched judging."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspkit.evaluate import reasons as R
from graspkit.evaluate.outcome import OutcomeParams
from graspkit.evaluate.pincher import evaluate_parallel, finger_samples
from graspkit.evaluate.world import make_world
from graspkit.grippers import PINCHER, WIDE_PARALLEL
from graspkit.transforms import frame_from_approach, pose_from_rt


def _down(x: float, z: float, closing=(1.0, 0.0, 0.0)) -> np.ndarray:
    return pose_from_rt(frame_from_approach(np.array([0.0, 0.0, -1.0]), np.asarray(closing, float)),
                        np.array([x, 0.0, z]))


@pytest.mark.parametrize("gripper", [PINCHER, WIDE_PARALLEL])
def test_finger_samples_lie_on_the_fingers_of_the_open_hand(gripper):
    params = OutcomeParams()
    s = finger_samples(gripper, params)
    left, right = s["tips"]
    w, th, dep = gripper.max_opening, gripper.finger_thickness, gripper.finger_depth
    assert np.all(right[:, 0] >= w / 2 - 1e-12) and np.all(right[:, 0] <= w / 2 + th + 1e-12)
    np.testing.assert_allclose(left[:, 0], -right[:, 0])
    assert np.all(np.abs(s["tips"][..., 1]) <= dep / 2 + 1e-12)
    assert np.all(np.abs(s["gap"][:, 0]) < w / 2)  # between the fingertips
    assert np.abs(s["palm"][:, 0]).max() == pytest.approx(w / 2 + th)
    # the inner-face cells tile the finger's face down to the closing depth
    zmax = min(gripper.finger_length, params.close_depth_max)
    assert s["close_area"].sum() == pytest.approx(dep * zmax)
    assert np.all(s["close_z"] < 0) and np.all(np.diff(s["close_z"]) < 0)


def test_batched_judging_equals_one_by_one_and_the_width_is_the_bar():
    bar = trimesh.creation.box((0.03, 0.20, 0.03))
    bar.apply_translation((0.0, 0.0, 0.015))
    world = make_world(bar, mass=0.2)
    poses = np.stack([_down(0.0, 0.012), _down(0.0, 0.012, (0.0, 1.0, 0.0)), _down(0.3, 0.012)])
    code, metrics = evaluate_parallel(world, poses, PINCHER, OutcomeParams())
    assert code.shape == (3,) and code[0] == R.OK
    assert metrics["width_m"][0] == pytest.approx(0.03, abs=1e-3)
    assert R.reason_of(int(code[1])) == R.NOT_FEASIBLE  # closing along the 20 cm side
    assert R.reason_of(int(code[2])) != ""  # nothing between the fingers
    for i in range(3):
        c1, m1 = evaluate_parallel(world, poses[i:i + 1], PINCHER, OutcomeParams())
        assert c1[0] == code[i]
        np.testing.assert_allclose(m1["width_m"], metrics["width_m"][i:i + 1], equal_nan=True)


def test_closing_direction_sign_does_not_matter_for_the_symmetric_hand():
    bar = trimesh.creation.box((0.03, 0.20, 0.03))
    bar.apply_translation((0.0, 0.0, 0.015))
    world = make_world(bar, mass=0.2)
    poses = np.stack([_down(0.0, 0.012, (1.0, 0.0, 0.0)), _down(0.0, 0.012, (-1.0, 0.0, 0.0))])
    code, metrics = evaluate_parallel(world, poses, PINCHER, OutcomeParams())
    assert code[0] == code[1] == R.OK
    assert metrics["width_m"][0] == pytest.approx(metrics["width_m"][1], abs=1e-9)
