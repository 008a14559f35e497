"""The roll dial: reference frames, the roll of a grasp, turning a grasp on the dial."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.robot.dial import ROLL_DIAL, roll_reference, set_roll, tool_roll
from graspkit.transforms import frame_from_approach, pose_from_rt


def _down(x: float, y: float, closing=(1.0, 0.0, 0.0)) -> np.ndarray:
    return pose_from_rt(frame_from_approach(np.array([0.0, 0.0, -1.0]), np.asarray(closing, float)),
                        np.array([x, y, 0.0]))


def test_reference_frames_are_rotations_with_z_the_approach_and_x_level():
    T = np.stack([_down(0.7, 0.1), _down(0.6, -0.3, (0.0, 1.0, 0.0))])
    R0 = roll_reference(T, "left")
    assert R0.shape == (2, 3, 3)
    np.testing.assert_allclose(np.einsum("nij,nik->njk", R0, R0), np.repeat(np.eye(3)[None], 2, 0), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R0), 1.0, atol=1e-12)
    np.testing.assert_allclose(R0[:, :, 2], T[:, :3, 2], atol=1e-12)
    np.testing.assert_allclose(R0[:, 2, 0], 0.0, atol=1e-12)  # x0 is horizontal


def test_set_roll_changes_the_dial_by_exactly_the_turn_and_keeps_the_approach():
    T = np.stack([_down(0.7, 0.1), _down(0.65, 0.25, (0.0, 1.0, 0.0))])
    for arm in ("left", "right"):
        for delta in (np.radians(25.0), -np.radians(60.0)):
            out = set_roll(T, delta, arm)
            d = np.mod(tool_roll(out, arm) - tool_roll(T, arm) - delta + np.pi, 2 * np.pi) - np.pi
            np.testing.assert_allclose(d, 0.0, atol=1e-9)
            np.testing.assert_allclose(out[:, :3, 2], T[:, :3, 2], atol=1e-12)
            np.testing.assert_allclose(out[:, :3, 3], T[:, :3, 3], atol=1e-12)


def test_a_half_turn_of_the_tool_is_a_half_turn_on_the_dial():
    T = _down(0.7, 0.0)
    flipped = T.copy()
    flipped[:3, :2] *= -1.0  # rotate 180 degrees about the approach
    d = np.mod(tool_roll(flipped)[0] - tool_roll(T)[0], 2 * np.pi)
    assert d == pytest.approx(np.pi, abs=1e-9)


def test_rolls_are_wrapped_and_every_mount_and_arm_has_a_dial():
    rng = np.random.default_rng(0)
    T = np.stack([set_roll(_down(0.7, 0.0), a)[0] for a in rng.uniform(-10, 10, 20)])
    rho = tool_roll(T)
    assert np.all(rho >= -np.pi) and np.all(rho < np.pi)
    assert {arm for _, arm in ROLL_DIAL} == {"left", "right"} and {"thesis", "stock"} <= {k for k, _ in ROLL_DIAL}
