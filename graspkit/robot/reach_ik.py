"""The IK search of :func:`~graspkit.robot.reach.filter_reachable`, every grasp at once.

For each grasp the seeds are tried in order: the nearest solution of the shipped library
(:mod:`graspkit.robot.seedlib`), the tuck-arms posture, the random-library seeds nearest the
target, the untucked posture, then the solution of the last grasp solved before it and random
seeds.  A seed counts when its descent converges, its solution is new (no joint 0.01 rad away from
one already found for this grasp), the pre-grasp converges from it, and, with collision checks,
neither configuration self-collides; after ``max_solutions`` colliding solutions the grasp is a
self-collision.  The descents of a stage run together (:func:`~graspkit.robot.ik_batch.dls_batch`),
each stage followed by the pre-grasps of its converged descents: first the stored solution of
every grasp, then the fixed seeds of the grasps still open, then the last solution and the random
seeds (drawn from ``rng`` in grasp order) of those still open.
Only the self-collision tests (Pinocchio and coal) run one configuration at a time.

References
----------
Thesis section 3.2.2 (IK of the Baxter arm, the pre-grasp along the approach).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .baxter import UNTUCK_Q, BaxterArm
from .ik import IKParams, pregrasp_pose
from .ik_batch import chain_of, dls_batch, nearest_seeds_batch
from .seedlib import nearest_stored

__all__ = ["solve_grasps"]


def _descend(a: BaxterArm, targets: np.ndarray, seeds: np.ndarray, ik: IKParams,
             pre_targets: np.ndarray | None, pre_ik: IKParams) -> tuple[np.ndarray, ...]:
    """Grasp descents from ``seeds (n, s, 7)`` and pre-grasp descents from each converged solution."""
    chain = chain_of(a)
    n, s = seeds.shape[:2]
    flat_T = np.repeat(targets, s, axis=0)
    q, conv, _ = dls_batch(chain, flat_T, seeds.reshape(-1, seeds.shape[2]), ik, a)
    q_pre = q.copy()
    conv_pre = conv.copy()
    if pre_targets is not None:
        k = np.flatnonzero(conv)
        qp, cp, _ = dls_batch(chain, np.repeat(pre_targets, s, axis=0)[k], q[k], pre_ik, a)
        q_pre[k], conv_pre[k] = qp, cp
    shape = (n, s)
    return q.reshape(n, s, -1), conv.reshape(shape), q_pre.reshape(n, s, -1), conv_pre.reshape(shape)


class _Walk:
    """Per-grasp state of the seed walk (solutions found, colliding ones, the reason so far)."""

    __slots__ = ("solutions", "found", "detail", "collided", "closed")

    def __init__(self) -> None:
        self.solutions: list[np.ndarray] = []
        self.found = 0
        self.detail = "grasp did not converge"
        self.collided = ""
        self.closed = False  # max_solutions colliding solutions: no further seed is tried


def _walk(a: BaxterArm, w: _Walk, q: np.ndarray, conv: np.ndarray, q_pre: np.ndarray, conv_pre: np.ndarray,
          check_pre: bool, check_collision: bool, max_solutions: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Go through one grasp's seeds in order; the first acceptable ``(q, q_pre)`` or None."""
    for s in np.flatnonzero(conv):
        qs = q[s]
        if any(np.abs(qs - o).max() < 1e-2 for o in w.solutions):
            continue  # the same solution again
        w.solutions.append(qs)
        if check_pre and not conv_pre[s]:
            w.detail = "pre-grasp did not converge"
            continue
        w.found += 1
        if check_collision and (a.self_collision(qs) or (check_pre and a.self_collision(q_pre[s]))):
            w.collided = "; ".join(f"{x}/{y}" for x, y in a.colliding_pairs(qs)[:2]) or "pre-grasp"
            if w.found >= max_solutions:
                w.closed = True
                return None
            continue
        return qs, q_pre[s]
    return None


def solve_grasps(a: BaxterArm, T: np.ndarray, p: Any, gen: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """IK of grasps and their pre-grasps, with the self-collision test.

    Parameters
    ----------
    a : BaxterArm
    T : (n, 4, 4) float
        Grasp poses in the base frame.
    p : ReachParams
    gen : numpy Generator
        For the random seeds.

    Returns
    -------
    status : (n,) int
        0 = solved, 1 = no IK, 2 = every solution found self-collides.
    q, q_pre : (n, 7) float
        The solutions (NaN where not solved).
    detail : list of str
        Why a grasp failed ("" when solved).
    """
    ik = p.ik
    n = len(T)
    pre_ik = IKParams(**{**ik.__dict__, "max_iter": max(ik.max_iter // 2, 10)})
    pre_T = pregrasp_pose(T, ik.pregrasp_distance) if p.check_pregrasp else None
    status = np.ones(n, dtype=np.int64)
    q_out = np.full((n, 7), np.nan)
    qpre_out = np.full((n, 7), np.nan)
    walks = [_Walk() for _ in range(n)]
    if not n:
        return status, q_out, qpre_out, []

    def stage(rows: np.ndarray, seeds: np.ndarray) -> None:
        res = _descend(a, T[rows], seeds, ik, None if pre_T is None else pre_T[rows], pre_ik)
        for j, i in enumerate(rows):  # per grasp: its solutions in seed order, the collision tests
            sol = _walk(a, walks[i], res[0][j], res[1][j], res[2][j], res[3][j], p.check_pregrasp,
                        p.check_collision, p.max_solutions)
            if sol is not None:
                status[i] = 0
                q_out[i], qpre_out[i] = sol

    def still_open() -> np.ndarray:
        return np.flatnonzero((status != 0) & ~np.array([w.closed for w in walks]))

    rows = np.arange(n)
    stored = nearest_stored(a, T) if p.stored_seeds else None
    if stored is not None:
        stage(rows, stored)
        rows = still_open()
    if len(rows):
        fixed = [np.broadcast_to(a.tuck, (len(rows), 1, 7))]
        if ik.n_library_seeds:
            fixed.append(nearest_seeds_batch(a, T[rows], ik.n_library_seeds))
        fixed.append(np.broadcast_to(UNTUCK_Q[a.arm], (len(rows), 1, 7)))
        stage(rows, np.concatenate(fixed, axis=1))

    open_ = still_open()
    if len(open_):
        solved = np.flatnonzero(status == 0)
        extra = []
        if len(solved):  # the solution of the last grasp solved before it (its own tuck seed when none)
            prev = np.searchsorted(solved, open_) - 1
            last = np.where(prev[:, None] >= 0, q_out[solved[np.maximum(prev, 0)]], a.tuck)
            extra.append(last[:, None, :])
        if ik.n_random_seeds:
            u = gen.random((len(open_), ik.n_random_seeds, 7))
            extra.append(a.lower + (a.upper - a.lower) * u)
        if extra:
            stage(open_, np.concatenate(extra, axis=1))
    detail = []
    for i, w in enumerate(walks):
        if status[i] == 0:
            detail.append("")
        elif w.found:
            status[i] = 2
            detail.append(w.collided)
        else:
            detail.append(w.detail)
    return status, q_out, qpre_out, detail
