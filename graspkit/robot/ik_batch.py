"""Many damped-least-squares IK descents at once, in NumPy: one array step per iteration.

:func:`~graspkit.robot.ik._dls` runs one descent with Pinocchio, a few C++ calls per iteration.
A reachability query runs dozens of descents per grasp (grasp and pre-grasp, several seeds), and
most of them, on unreachable grasps, run until they stall.  Here the forward kinematics, the
tool frame's local Jacobian, the SE(3) logarithm and the damped least-squares step are written
for the arm's serial chain of revolute joints and evaluated on ``(B, ...)`` arrays, every (target,
seed) pair of a query in the same step.  The iteration is the one of :func:`~graspkit.robot.ik._dls`
(same error, step, active set, step clamp, joint clamp, stall rule); each descent stops on its own
and the active ones are compacted, so a step costs what the descents still running cost.

The chain (joint placements, the tool frame) is read once from the loaded Pinocchio model; the
tests check the kinematics against Pinocchio's.

References
----------
Thesis section 3.2.2 (IK of the Baxter arm).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ModelFileError
from .baxter import BaxterArm

__all__ = ["Chain", "chain_of", "chain_fk", "chain_jacobian", "log6_batch", "dls_batch", "seed_library",
           "nearest_seeds_batch", "nearest_in"]


@dataclass(frozen=True)
class Chain:
    """A serial chain of revolute joints about their local z axes (Baxter's arm, ``JointModelRZ``).

    Attributes
    ----------
    rot, pos : (J, 3, 3) float, (J, 3) float
        Placement of joint ``j`` in the frame of joint ``j - 1`` (the first: in the base), at zero angle.
    tool_rot, tool_pos : (3, 3) float, (3,) float
        The tool frame in the last joint's frame.
    lower, upper : (J,) float
        Joint limits (rad).
    """

    rot: np.ndarray
    pos: np.ndarray
    tool_rot: np.ndarray
    tool_pos: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def chain_of(arm: BaxterArm) -> Chain:
    """The arm's chain, read from its Pinocchio model once and kept on the arm."""
    chain = arm.__dict__.get("_chain")
    if chain is None:
        m = arm.model
        kinds = {m.joints[j].shortname() for j in range(1, m.njoints)}
        parents = list(m.parents)[1:]
        if kinds != {"JointModelRZ"} or parents != list(range(m.njoints - 1)):
            raise ModelFileError(f"the batched IK needs a serial chain of z revolute joints, got {sorted(kinds)}")
        P = np.array([m.jointPlacements[j].homogeneous for j in range(1, m.njoints)])
        frame = m.frames[arm.tool_frame]
        if frame.parentJoint != m.njoints - 1:
            raise ModelFileError(f"the tool frame must hang on the last joint ({m.njoints - 1}), "
                                 f"got joint {frame.parentJoint}")
        F = np.array(frame.placement.homogeneous)
        chain = Chain(P[:, :3, :3].copy(), P[:, :3, 3].copy(), F[:3, :3].copy(), F[:3, 3].copy(),
                      np.array(arm.lower, dtype=np.float64), np.array(arm.upper, dtype=np.float64))
        arm.__dict__["_chain"] = chain
    return chain


def chain_fk(chain: Chain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint frames and the tool frame in the base, for ``(B, J)`` configurations (rad).

    Returns
    -------
    axes : (B, J, 3) float
        Each joint's rotation axis (its frame's z) in the base.
    origins : (B, J, 3) float
        Each joint's origin in the base (m).
    tool_rot : (B, 3, 3) float
    tool_pos : (B, 3) float
    """
    B, J = q.shape
    c, s = np.cos(q), np.sin(q)
    # each joint's placement times its rotation about z, all joints at once: (B, J, 3, 3)
    Z = np.zeros((B, J, 3, 3))
    Z[:, :, 0, 0] = c
    Z[:, :, 1, 1] = c
    Z[:, :, 0, 1] = -s
    Z[:, :, 1, 0] = s
    Z[:, :, 2, 2] = 1.0
    PZ = chain.rot @ Z
    axes = np.empty((B, J, 3))
    origins = np.empty((B, J, 3))
    R = PZ[:, 0]
    p = np.broadcast_to(chain.pos[0], (B, 3))
    origins[:, 0] = p
    axes[:, 0] = R[:, :, 2]
    for j in range(1, J):  # the chain's joints, not the data: 7 steps for Baxter
        p = p + R @ chain.pos[j]
        R = R @ PZ[:, j]
        axes[:, j] = R[:, :, 2]
        origins[:, j] = p
    return axes, origins, R @ chain.tool_rot, p + R @ chain.tool_pos


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (``np.cross`` without its axis bookkeeping)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def chain_jacobian(axes: np.ndarray, origins: np.ndarray, tool_rot: np.ndarray, tool_pos: np.ndarray
                   ) -> np.ndarray:
    """``(B, 6, J)`` Jacobian of the tool frame in its own (local) frame: rows ``(v, w)``."""
    lin = _cross(axes, tool_pos[:, None, :] - origins)  # (B, J, 3), base frame
    Rt = np.swapaxes(tool_rot, 1, 2)
    return np.concatenate([Rt @ np.swapaxes(lin, 1, 2), Rt @ np.swapaxes(axes, 1, 2)], axis=1)


def _log3(R: np.ndarray) -> np.ndarray:
    """``(B, 3)`` rotation vectors of ``(B, 3, 3)`` rotations (angle in [0, pi])."""
    vee = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    cos = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    sin = np.sqrt(np.maximum(1.0 - cos * cos, 0.0))
    small = theta < 1e-4
    near_pi = np.pi - theta < 1e-3
    scale = np.where(small, 0.5 + theta * theta / 12.0, theta / (2.0 * np.where(small | near_pi, 1.0, sin)))
    w = scale[:, None] * vee
    if near_pi.any():  # the axis from the symmetric part: R + I = 2 a a^T at pi
        k = np.flatnonzero(near_pi)
        Bm = (R[k] + np.eye(3)) / 2.0
        i = np.argmax(np.diagonal(Bm, axis1=1, axis2=2), axis=1)
        a = Bm[np.arange(len(k)), :, i] / np.sqrt(np.maximum(Bm[np.arange(len(k)), i, i], 1e-300))[:, None]
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        sign = np.where(np.einsum("ij,ij->i", a, vee[k]) < 0, -1.0, 1.0)
        w[k] = (theta[k] * sign)[:, None] * a
    return w


def log6_batch(tool_rot: np.ndarray, tool_pos: np.ndarray, target_rot: np.ndarray, target_pos: np.ndarray
               ) -> np.ndarray:
    """``(B, 6)`` body twists ``log6(tool^-1 target)`` as ``(v, w)``, Pinocchio's convention."""
    Rt = np.swapaxes(tool_rot, 1, 2)
    R = Rt @ target_rot
    p = (Rt @ (target_pos - tool_pos)[:, :, None])[:, :, 0]
    w = _log3(R)
    t2 = np.einsum("ij,ij->i", w, w)
    t = np.sqrt(t2)
    small = t < 1e-4
    ts = np.where(small, 1.0, t)
    st, ct = np.sin(ts), np.cos(ts)
    one_m_ct = np.where(small, 1.0, 1.0 - ct)
    alpha = np.where(small, 1.0 - t2 / 12.0 - t2 * t2 / 720.0, ts * st / (2.0 * one_m_ct))
    beta = np.where(small, 1.0 / 12.0 + t2 / 720.0, 1.0 / (ts * ts) - st / (2.0 * ts * one_m_ct))
    v = alpha[:, None] * p - 0.5 * _cross(w, p) + (beta * np.einsum("ij,ij->i", w, p))[:, None] * w
    return np.concatenate([v, w], axis=1)


#: With this many descents left (or fewer), the rest run one by one with Pinocchio
#: (:func:`~graspkit.robot.ik._dls`): an array step costs its fixed overhead however few remain.
TAIL = 4


def dls_batch(chain: Chain, targets: np.ndarray, q0: np.ndarray, p: Any, arm: BaxterArm | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run ``B`` damped-least-squares descents together.

    Parameters
    ----------
    chain : Chain
    targets : (B, 4, 4) float
        Wanted tool poses in the base frame.
    q0 : (B, J) float
        Start configurations (rad); clamped to the limits first.
    p : IKParams
        ``max_iter``, ``pos_tol``, ``rot_tol``, ``damping``, ``max_step``, ``stall_iter``.
    arm : BaxterArm, optional
        The arm of ``chain``: the last :data:`TAIL` descents finish with Pinocchio.

    Returns
    -------
    q : (B, J) float
        Where each descent stopped (the solution where it converged).
    converged : (B,) bool
        Position and rotation errors under the tolerances.
    iterations : (B,) int
    """
    lower, upper = chain.lower, chain.upper
    B = len(q0)
    q = np.minimum(np.maximum(np.asarray(q0, dtype=np.float64), lower), upper)
    conv = np.zeros(B, dtype=bool)
    iters = np.zeros(B, dtype=np.int64)
    if B == 0:
        return q, conv, iters
    tgt_R = np.ascontiguousarray(targets[:, :3, :3])
    tgt_p = np.ascontiguousarray(targets[:, :3, 3])
    lam2 = (p.damping ** 2) * np.eye(6)
    lo_edge, hi_edge = lower + 1e-9, upper - 1e-9
    pos_tol2, rot_tol2 = p.pos_tol ** 2, p.rot_tol ** 2
    act = np.arange(B)
    qa = q.copy()
    best = np.full(B, np.inf)
    best_it = np.zeros(B, dtype=np.int64)
    for it in range(1, p.max_iter + 1):
        if arm is not None and len(act) <= TAIL:
            _finish(arm, targets, act, qa, it, best, best_it, p, q, conv, iters)
            act = act[:0]
            break
        axes, origins, tR, tp = chain_fk(chain, qa)
        err = log6_batch(tR, tp, tgt_R[act], tgt_p[act])
        pe2 = np.einsum("ij,ij->i", err[:, :3], err[:, :3])
        re2 = np.einsum("ij,ij->i", err[:, 3:], err[:, 3:])
        ok = (pe2 < pos_tol2) & (re2 < rot_tol2)
        e = np.sqrt(pe2) + np.sqrt(re2)
        better = e < 0.99 * best[act]
        best[act[better]] = e[better]
        best_it[act[better]] = it
        stall = ~ok & ~better & (it - best_it[act] >= p.stall_iter)
        stop = ok | stall
        if stop.any():
            done = act[stop]
            q[done] = qa[stop]
            conv[done] = ok[stop]
            iters[done] = it
            keep = ~stop
            act, qa, err = act[keep], qa[keep], err[keep]
            axes, origins, tR, tp = axes[keep], origins[keep], tR[keep], tp[keep]
            if not len(act):
                break
        J = chain_jacobian(axes, origins, tR, tp)
        Jt = np.swapaxes(J, 1, 2)
        dq = (Jt @ np.linalg.solve(J @ Jt + lam2, err[:, :, None]))[:, :, 0]
        blocked = ((qa <= lo_edge) & (dq < 0)) | ((qa >= hi_edge) & (dq > 0))
        rows = np.flatnonzero(blocked.any(axis=1))
        if len(rows):  # active set: freeze joints at a limit that the step pushes further out
            Jb = J[rows] * ~blocked[rows][:, None, :]
            Jbt = np.swapaxes(Jb, 1, 2)
            d = (Jbt @ np.linalg.solve(Jb @ Jbt + lam2, err[rows][:, :, None]))[:, :, 0]
            d[blocked[rows]] = 0.0
            dq[rows] = d
        n = np.abs(dq).max(axis=1)
        big = n > p.max_step
        dq[big] *= (p.max_step / n[big])[:, None]
        qa = np.minimum(np.maximum(qa + dq, lower), upper)
    if len(act):  # out of iterations: the last step's configuration, not converged
        q[act] = qa
        iters[act] = p.max_iter
    return q, conv, iters


def _finish(arm: BaxterArm, targets: np.ndarray, act: np.ndarray, qa: np.ndarray, it: int, best: np.ndarray,
            best_it: np.ndarray, p: Any, q: np.ndarray, conv: np.ndarray, iters: np.ndarray) -> None:
    """Continue the descents ``act`` from iteration ``it`` one by one with Pinocchio."""
    import pinocchio as pin

    from .ik import _dls

    for j, b in enumerate(act):
        qb, pe, re, n = _dls(arm, pin.SE3(targets[b]), qa[j], p, arm.lower, arm.upper, start_iter=it,
                             best=float(best[b]), best_it=int(best_it[b]))
        q[b], conv[b], iters[b] = qb, pe < p.pos_tol and re < p.rot_tol, n


def seed_library(arm: BaxterArm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arm's fixed seed library: 2048 configurations drawn inside the limits with seed 0.

    Returns ``(qs (2048, 7), tool positions (2048, 3), tool rotations (2048, 9))``, built once per
    arm (about a millisecond with :func:`chain_fk`) and kept on it.
    """
    if arm._library is None:
        rng = np.random.default_rng(0)
        qs = arm.lower + (arm.upper - arm.lower) * rng.random((2048, len(arm.lower)))
        try:
            _, _, R, pos = chain_fk(chain_of(arm), qs)
        except ModelFileError:  # another arm's chain (the UR's y joints): Pinocchio's FK, one by one
            T = arm.fk_batch(qs)
            R, pos = T[:, :3, :3], T[:, :3, 3].copy()
        arm._library = (qs, pos, R.reshape(-1, 9))
    return arm._library


def nearest_seeds_batch(arm: BaxterArm, targets: np.ndarray, k: int = 3) -> np.ndarray:
    """``(M, k, 7)``: per target, the ``k`` library configurations nearest in tool pose, nearest first.

    Distance = position error (m) + 0.3 m x the chordal rotation error, as
    :meth:`~graspkit.robot.baxter.BaxterArm.nearest_seeds`.
    """
    qs, pos, rot = seed_library(arm)
    return nearest_in(qs, pos, rot, targets, k)


def nearest_in(qs: np.ndarray, pos: np.ndarray, rot: np.ndarray, targets: np.ndarray, k: int) -> np.ndarray:
    """``(M, k, J)``: the ``k`` configurations of ``qs`` whose tool poses (``pos (N, 3)``, ``rot (N, 9)``)
    are nearest each target (``(M, 4, 4)``), nearest first."""
    T = np.asarray(targets, dtype=np.float64).reshape(-1, 4, 4)
    if k <= 0 or not len(T) or not len(qs):
        return np.zeros((len(T), 0, qs.shape[1]))
    k = min(k, len(qs))
    dp = np.empty((len(T), len(qs)))
    for a in range(0, len(T), 256):  # chunks of targets: (256, N, 3) at most
        d = pos[None, :, :] - T[a:a + 256, None, :3, 3]
        dp[a:a + 256] = np.sqrt(np.einsum("ijk,ijk->ij", d, d))
    # chordal rotation distance ||R_i - R||_F / sqrt(8) = sqrt((3 - tr(R_i^T R)) / 4)
    dr = np.sqrt(np.maximum(3.0 - T[:, :3, :3].reshape(-1, 9) @ rot.T, 0.0) / 4.0)
    cost = dp + 0.3 * dr
    idx = np.argpartition(cost, k - 1, axis=1)[:, :k] if k < len(qs) else np.tile(np.arange(len(qs)), (len(T), 1))
    order = np.argsort(np.take_along_axis(cost, idx, axis=1), axis=1, kind="stable")
    return qs[np.take_along_axis(idx, order, axis=1)]
