"""Reachability filter of the free-wrist UR arm, with the same reasons as Baxter's.

:func:`filter_reachable_ur` runs the checks of :func:`graspkit.robot.reach.filter_reachable` in
the same order, cheapest first:

1. ``out_of_workspace``: the tool centre outside the work box or farther from the shoulder than
   the links plus the tool reach (vectorised);
2. the wrist-3 centre, rigidly fixed to the tool on its axis, farther from the shoulder than the
   links allow: ``no_ik`` (no solution can exist; vectorised);
3. ``no_ik``: neither the grasp nor its pre-grasp (10 cm back along the approach) solves with the
   damped-least-squares IK of :mod:`graspkit.robot.ik`, from the home posture, library seeds near
   the target, the last solution found and a random seed;
4. ``self_collision``: every IK solution found collides (the arm's links, the pedestal and the
   tool's palm and fingers; SRDF pairs removed).

``w1_dead_zone`` never occurs: the UR's wrist joints turn +-2 pi, so every roll is in range.

References
----------
Thesis chapter 6 (a wrist that can take any rotation), section 5.3 ("grasp not reachable").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..grasp import Grasps
from ..transforms import check_pose
from .reach import REJECT_REASONS, ReachParams, _solve_one, grasps_in_base
from .ur import URArm, URMount, load_ur, ur_seeds

__all__ = ["UR_WORKSPACE_BOX", "default_ur_params", "ur_workspace_mask", "ur_comfort", "filter_reachable_ur"]

#: Work box of the UR's tool centre (m, base frame): 1.2 m around the base, from 0.8 m below it
#: (the tote floor is 0.43 m below) to 1.2 m above.
UR_WORKSPACE_BOX = ((-1.2, 1.2), (-1.2, 1.2), (-0.8, 1.2))


def default_ur_params() -> ReachParams:
    """:class:`~graspkit.robot.reach.ReachParams` for the UR: its work box, no dead-zone pre-check."""
    return ReachParams(workspace_box=UR_WORKSPACE_BOX, dead_zone_precheck=False)


def ur_workspace_mask(tool2base: Any, arm: URArm, params: ReachParams | None = None, *,
                      orientation: bool = False) -> np.ndarray:
    """Boolean ``(M,)``: grasps that pass the cheap workspace checks of the UR.

    Parameters
    ----------
    tool2base : (M, 4, 4) float
        Grasp poses in the UR base frame (m).
    arm : URArm
    params : ReachParams, optional
        Gives the work box and the slack.
    orientation : bool
        False: the tool centre in the work box and within the links plus the tool of the
        shoulder.  True: the wrist-3 centre, fixed to the tool in the grasp's orientation, within
        the links' reach of the shoulder.
    """
    p = params or default_ur_params()
    T = check_pose(tool2base, name="tool2base").reshape(-1, 4, 4)
    bound = arm.wrist_bound + p.reach_slack
    if orientation:
        w = T[:, :3, :3] @ arm.wrist_in_tool + T[:, :3, 3]
        return np.linalg.norm(w - arm.shoulder, axis=1) <= bound
    box = np.asarray(p.workspace_box, dtype=float)
    pos = T[:, :3, 3]
    in_box = np.all((pos >= box[:, 0]) & (pos <= box[:, 1]), axis=1)
    return in_box & (np.linalg.norm(pos - arm.shoulder, axis=1) <= bound + np.linalg.norm(arm.wrist_in_tool))


def ur_comfort(q: Any, arm: URArm) -> np.ndarray:
    """Comfort of UR configurations: ``-sqrt(mean(((q - home) / pi)^2))``, 0 at home, higher is better.

    Parameters
    ----------
    q : (..., 6) float
        Joint angles (rad).
    arm : URArm
        Gives the home posture.

    Returns
    -------
    (...,) float
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (6,):
        raise InvalidParameterError(f"q must have shape (..., 6), got {q.shape}")
    return -np.sqrt(np.mean(((q - arm.tuck) / np.pi) ** 2, axis=-1))


def filter_reachable_ur(
    grasps: Grasps,
    robot: str = "ur5",
    *,
    cloud2base: Any = None,
    mount: URMount | None = None,
    params: ReachParams | None = None,
    rng: None | int | np.random.Generator = 0,
) -> tuple[Grasps, Grasps]:
    """Split grasps into those the UR arm can execute and those it cannot, with reasons.

    Parameters
    ----------
    grasps : Grasps
        ``tool2cloud`` poses from any planner (best first).
    robot : str
        A UR model name (``"ur5"``).
    cloud2base : (4, 4) float, optional
        Pose of the cloud frame in the UR base (``base_link``); identity by default.  For the
        bundled cell, ``graspkit.robot.arms.robot_workcell("ur5").tote2base``.
    mount : URMount, optional
        Default the ``wide`` gripper on the flange.
    params : ReachParams, optional
        Default :func:`default_ur_params`.
    rng : None, int or Generator
        For the random IK seeds.

    Returns
    -------
    kept, rejected : Grasps
        As :func:`graspkit.robot.reach.filter_reachable`: ``kept.meta["q"]`` and
        ``["q_pregrasp"]`` are ``(M, 6)`` joint solutions (rad), ``meta["comfort"]`` is
        :func:`ur_comfort`; ``rejected.meta["reject_reason"]`` is one of
        :data:`~graspkit.robot.reach.REJECT_REASONS` (never ``"w1_dead_zone"``).
    """
    from .._validate import as_rng

    T = grasps_in_base(grasps, cloud2base)
    a = load_ur(robot, mount)
    p = params or default_ur_params()
    gen = as_rng(rng)
    n = len(grasps)

    reason = np.full(n, "", dtype=object)
    detail = np.full(n, "", dtype=object)
    qs = np.full((n, 6), np.nan)
    qpre = np.full((n, 6), np.nan)
    if n:
        ws = ur_workspace_mask(T, a, p)
        reason[~ws] = "out_of_workspace"
        detail[~ws] = "beyond the arm's reach or outside the work box"
        wrist_ok = ur_workspace_mask(T, a, p, orientation=True)
        far = ws & ~wrist_ok
        reason[far] = "no_ik"
        detail[far] = "wrist centre beyond the arm's reach in this orientation"
        last_ok: np.ndarray | None = None
        ik = p.ik
        for i in np.flatnonzero(ws & wrist_ok):  # the IK is per grasp (one C++ descent each)
            seeds = ur_seeds(a, T[i], ik.n_library_seeds, ik.n_random_seeds, gen,
                             [] if last_ok is None else [last_ok])
            status, sol, why = _solve_one(a, T[i], seeds, p)
            if status == 0:
                qs[i], qpre[i] = sol
                last_ok = sol[0]
            else:
                reason[i] = "no_ik" if status == 1 else "self_collision"
                detail[i] = why

    ok = reason == ""
    src = np.arange(n)
    kept = grasps.take(np.flatnonzero(ok))
    kept.meta.update(q=qs[ok], q_pregrasp=qpre[ok], comfort=ur_comfort(qs[ok], a), source_index=src[ok])
    rejected = grasps.take(np.flatnonzero(~ok))
    rejected.meta.update(reject_reason=reason[~ok].astype(str), reject_detail=detail[~ok].astype(str),
                         source_index=src[~ok])
    counts = {r: int((reason == r).sum()) for r in REJECT_REASONS if (reason == r).any()}
    robot_name = f"{robot} with {a.mount.gripper} on the flange"
    kept.info = {**grasps.info, "robot": robot_name, "rejected": counts}
    if not len(kept):
        kept.info["reason"] = "grasp not reachable: " + (", ".join(f"{v} {k}" for k, v in counts.items()) or "no grasp")
    rejected.info = {**grasps.info, "robot": robot_name, "rejected": counts}
    return kept, rejected
