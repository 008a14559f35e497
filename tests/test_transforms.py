"""Round trips and invariants of graspkit.transforms over seeded random inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from graspkit import transforms as tf
from graspkit.errors import InvalidPoseError

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return tf.matrix_from_quat_xyzw(q)


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_quaternion_round_trip(seed: int) -> None:
    rng = np.random.default_rng(seed)
    R = random_rotations(rng, 64)
    q = tf.quat_xyzw_from_matrix(R)
    assert np.all(q[:, 3] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(tf.matrix_from_quat_xyzw(q), R, atol=1e-10)
    np.testing.assert_allclose(tf.matrix_from_quat_wxyz(tf.quat_wxyz_from_matrix(R)), R, atol=1e-10)


def test_quaternion_near_180_degrees() -> None:
    # Rotations by pi have a zero scalar part: the branch on the largest diagonal must handle them.
    for axis in np.eye(3):
        R = tf.matrix_from_axis_angle(axis, np.pi)
        np.testing.assert_allclose(tf.matrix_from_quat_xyzw(tf.quat_xyzw_from_matrix(R)), R, atol=1e-12)


def test_known_quaternion_order() -> None:
    R = tf.rot_z(np.pi / 2)
    np.testing.assert_allclose(tf.quat_xyzw_from_matrix(R), [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(tf.quat_wxyz_from_matrix(R), [np.sqrt(0.5), 0, 0, np.sqrt(0.5)], atol=1e-12)


def test_elementary_rotations_match_thesis_equations() -> None:
    t = 0.3
    c, s = np.cos(t), np.sin(t)
    np.testing.assert_allclose(tf.rot_x(t), [[1, 0, 0], [0, c, -s], [0, s, c]])
    np.testing.assert_allclose(tf.rot_y(t), [[c, 0, s], [0, 1, 0], [-s, 0, c]])
    np.testing.assert_allclose(tf.rot_z(t), [[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert tf.rot_z(np.zeros(5)).shape == (5, 3, 3)


@settings(max_examples=40, deadline=None)
@given(seeds)
def test_quaternion_product_is_composition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    R1, R2 = random_rotations(rng, 2)
    q = tf.quat_multiply_xyzw(tf.quat_xyzw_from_matrix(R2), tf.quat_xyzw_from_matrix(R1))
    np.testing.assert_allclose(tf.matrix_from_quat_xyzw(q), R2 @ R1, atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(seeds)
def test_axis_angle_round_trip(seed: int) -> None:
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(16, 3))
    angle = rng.uniform(0, np.pi, size=16)
    R = tf.matrix_from_axis_angle(axis, angle)
    a2, t2 = tf.axis_angle_from_matrix(R)
    np.testing.assert_allclose(tf.matrix_from_axis_angle(a2, t2), R, atol=1e-9)
    np.testing.assert_allclose(t2, angle, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(seeds)
def test_pose_inverse_and_points(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T = tf.pose_from_rt(random_rotations(rng, 1)[0], rng.normal(size=3))
    pts = rng.normal(size=(10, 3))
    back = tf.transform_points(tf.invert_pose(T), tf.transform_points(T, pts))
    np.testing.assert_allclose(back, pts, atol=1e-12)
    np.testing.assert_allclose(tf.compose(T, tf.invert_pose(T)), np.eye(4), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(seeds)
def test_frame_from_approach(seed: int) -> None:
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(20, 3))
    hint = rng.normal(size=(20, 3))
    R = tf.frame_from_approach(z, hint)
    tf.check_rotation(R)
    np.testing.assert_allclose(R[..., 2], z / np.linalg.norm(z, axis=1, keepdims=True), atol=1e-12)
    # x lies in the plane spanned by the approach and the hint, on the hint's side
    assert np.all(np.einsum("ij,ij->i", R[..., 0], hint) >= -1e-12)


def test_frame_from_approach_parallel_hint_falls_back() -> None:
    R = tf.frame_from_approach([0, 0, -1], [0, 0, 1])
    tf.check_rotation(R)
    np.testing.assert_allclose(R[:, 2], [0, 0, -1])


def test_check_pose_errors() -> None:
    with pytest.raises(InvalidPoseError, match="shape"):
        tf.check_pose(np.eye(3))
    bad = np.eye(4)
    bad[0, 0] = 2
    with pytest.raises(InvalidPoseError, match="not a proper rotation"):
        tf.check_pose(bad)
    refl = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(InvalidPoseError):
        tf.check_pose(refl)
    nan = np.eye(4)
    nan[0, 3] = np.nan
    with pytest.raises(InvalidPoseError, match="non-finite"):
        tf.check_pose(nan)
    with pytest.raises(InvalidPoseError):
        tf.matrix_from_quat_xyzw([0, 0, 0, 0])


def test_orthonormal_axis_is_unit_and_perpendicular_batched_and_single():
    from graspkit.transforms import orthonormal_axis

    rng = np.random.default_rng(3)
    v = rng.normal(size=(50, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[0] = [1.0, 0.0, 0.0]  # the helper axis switches near x
    u = orthonormal_axis(v)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", u, v), 0.0, atol=1e-12)
    np.testing.assert_allclose(orthonormal_axis(v[7]), u[7], atol=0)
