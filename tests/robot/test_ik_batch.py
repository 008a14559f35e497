"""The batched NumPy IK against Pinocchio, and the shipped seed library."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from graspkit.robot import filter_reachable, load_arm  # noqa: E402
from graspkit.robot.ik import IKParams, _dls  # noqa: E402
from graspkit.robot.ik_batch import (chain_fk, chain_jacobian, chain_of, dls_batch, log6_batch,  # noqa: E402
                                     nearest_seeds_batch)
from graspkit.robot.reach import ReachParams  # noqa: E402
from graspkit.robot.seedlib import SEEDS_FILE, library_targets, nearest_stored, stored_solutions  # noqa: E402
from graspkit.grasp import Grasps  # noqa: E402


@pytest.fixture(scope="module", params=["thesis", "stock"])
def arm(request):
    return load_arm("left", request.param)


def _random_q(arm, n, seed):
    rng = np.random.default_rng(seed)
    return arm.lower + (arm.upper - arm.lower) * rng.random((n, 7))


def test_fk_and_jacobian_match_pinocchio(arm) -> None:
    qs = _random_q(arm, 40, 1)
    axes, origins, R, p = chain_fk(chain_of(arm), qs)
    T = arm.fk_batch(qs)
    np.testing.assert_allclose(R, T[:, :3, :3], atol=1e-12)
    np.testing.assert_allclose(p, T[:, :3, 3], atol=1e-12)
    J = chain_jacobian(axes, origins, R, p)
    for i in range(5):
        pin.computeJointJacobians(arm.model, arm.data, qs[i])
        pin.updateFramePlacement(arm.model, arm.data, arm.tool_frame)
        ref = pin.getFrameJacobian(arm.model, arm.data, arm.tool_frame, pin.LOCAL)
        np.testing.assert_allclose(J[i], ref, atol=1e-12)


def test_log6_matches_pinocchio_including_half_turns() -> None:
    rng = np.random.default_rng(2)
    n = 30
    A = np.array([pin.SE3.Random().homogeneous for _ in range(n)])
    B = np.array([pin.SE3.Random().homogeneous for _ in range(n)])
    # half turns about random axes (the axis comes from the symmetric part there)
    axis = rng.normal(size=(5, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    for k in range(5):
        B[k] = A[k].copy()
        B[k][:3, :3] = A[k][:3, :3] @ pin.exp3(axis[k] * (np.pi - 1e-6 * k))
    got = log6_batch(A[:, :3, :3], A[:, :3, 3], B[:, :3, :3], B[:, :3, 3])
    ref = np.array([pin.log6(pin.SE3(a).actInv(pin.SE3(b))).vector for a, b in zip(A, B)])
    np.testing.assert_allclose(got[5:], ref[5:], atol=1e-10)
    np.testing.assert_allclose(got[:5], ref[:5], atol=1e-5)  # 1e-6 rad from a half turn
    assert np.all(np.abs(np.linalg.norm(got[:5, 3:], axis=1) - np.pi) < 1e-4)


def test_dls_batch_reproduces_the_pinocchio_descent(arm) -> None:
    p = IKParams()
    q0 = _random_q(arm, 40, 3)
    targets = arm.fk_batch(_random_q(arm, 40, 4))
    q, conv, iters = dls_batch(chain_of(arm), targets, q0, p)
    for i in range(40):
        qi, pe, re, it = _dls(arm, pin.SE3(targets[i]), q0[i], p, arm.lower, arm.upper)
        assert (pe < p.pos_tol and re < p.rot_tol) == conv[i]
        assert it == iters[i]
        if conv[i]:
            np.testing.assert_allclose(q[i], qi, atol=1e-9)
    assert conv.sum() > 10  # a test that means something: many descents converge
    done = arm.fk_batch(q[conv])
    np.testing.assert_allclose(done[:, :3, 3], targets[conv][:, :3, 3], atol=2e-3)


def test_dls_batch_tail_with_pinocchio_gives_the_same_descents(arm) -> None:
    p = IKParams()
    q0 = _random_q(arm, 30, 6)
    targets = arm.fk_batch(_random_q(arm, 30, 7))
    q_np, conv_np, it_np = dls_batch(chain_of(arm), targets, q0, p)
    q_tail, conv_tail, it_tail = dls_batch(chain_of(arm), targets, q0, p, arm)
    np.testing.assert_array_equal(conv_np, conv_tail)
    np.testing.assert_array_equal(it_np, it_tail)
    np.testing.assert_allclose(q_tail[conv_tail], q_np[conv_np], atol=1e-9)


def test_nearest_seeds_batch_matches_the_per_target_lookup(arm) -> None:
    targets = arm.fk_batch(_random_q(arm, 6, 5))
    batch = nearest_seeds_batch(arm, targets, 3)
    for T, b in zip(targets, batch):
        np.testing.assert_array_equal(b, arm.nearest_seeds(T, 3))


def test_seed_library_is_shipped_and_converges_fast() -> None:
    assert SEEDS_FILE.exists() and SEEDS_FILE.with_suffix(".json").exists()
    arm = load_arm("left")
    qs, pos, rot = stored_solutions(arm)
    assert qs.shape == (2000, 7) and pos.shape == (2000, 3)
    assert arm.within_limits(qs).all()
    targets = library_targets(n=40, rng=7)
    seeds = nearest_stored(arm, targets)
    assert seeds.shape == (40, 1, 7)
    q, conv, iters = dls_batch(chain_of(arm), targets, seeds[:, 0], IKParams())
    assert conv.sum() >= 10
    assert np.median(iters[conv]) <= 10


def test_filter_with_and_without_the_library_agree() -> None:
    T = library_targets(n=120, rng=11)
    g = Grasps(T, np.linspace(1, 0, len(T)), gripper="pincher", method="test")
    kept_a, rej_a = filter_reachable(g, "left")
    kept_b, rej_b = filter_reachable(g, "left", params=ReachParams(stored_seeds=False))
    a, b = set(kept_a.meta["source_index"].tolist()), set(kept_b.meta["source_index"].tolist())
    assert len(a) > 20
    assert len(a ^ b) <= 2  # only the order of the solutions found differs
    arm = load_arm("left")
    fk = arm.fk_batch(kept_a.meta["q"])
    np.testing.assert_allclose(fk[:, :3, 3], kept_a.poses[:, :3, 3], atol=2e-3)
