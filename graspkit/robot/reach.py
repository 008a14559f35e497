"""Reachability filter: which grasps can Baxter execute, and why not the others.

``robot="ur5"`` sends the grasps to the free-wrist UR arm's filter
(:mod:`graspkit.robot.ur_reach`), which gives the same reasons.

:func:`filter_reachable` runs cheap vectorised checks first and the IK only on what survives:

1. **out of workspace**: the tool centre farther from the shoulder than the arm and tool can
   reach, or outside a box around the robot (a grasp behind the robot's back).  Then, for the
   orientation asked for: the W1 joint centre (rigidly fixed to the tool) farther from the
   shoulder than the links allow; such a grasp is reported as a W1 dead zone when its roll is in
   the dead zone, else as "no IK" (no solution can exist);
2. **W1 dead zone** (thesis mount): a near-vertical grasp whose roll on the W1 dial
   (:func:`~graspkit.robot.dial.tool_roll`) lies deep inside Table 3.3's dead zone;
3. **no IK**: neither the grasp nor its pre-grasp (10 cm back along the approach) solves with
   the damped-least-squares IK, from the tuck-arms seed, library seeds near the target, the
   untucked seed, the solution of the last grasp solved before it and random seeds; the descents
   of all grasps run together (:mod:`graspkit.robot.reach_ik`).  A failure whose roll is in the
   dead zone (no margin) is reported as ``"w1_dead_zone"`` too;
4. **self-collision**: every IK solution found collides (Pinocchio + coal, SRDF pairs removed).

The kept grasps keep their order; the rejected ones carry ``meta["reject_reason"]`` (one of
:data:`REJECT_REASONS`) and ``meta["reject_detail"]``.  This is the thesis's "grasp not
reachable" failure.

References
----------
Thesis section 3.2.2 (Table 3.3, the two challenges of the mount), 5.3 ("Grasp not reachable",
Figures 5.1 and 5.2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..grasp import Grasps
from ..transforms import check_pose
from .baxter import BaxterArm, check_arm, default_mount, load_arm
from .comfort import comfort_score
from .ik import IKParams, _dls, pregrasp_pose
from .limits import DEFAULT_LIMITS, WristLimits, w1_in_dead_zone
from .dial import tool_roll
from .reach_ik import solve_grasps

__all__ = ["REJECT_REASONS", "ReachParams", "workspace_mask", "dead_zone_mask", "filter_reachable", "reach_report"]

#: The reasons a grasp is rejected, in the order they are checked.
REJECT_REASONS = ("out_of_workspace", "w1_dead_zone", "no_ik", "self_collision")


@dataclass(frozen=True)
class ReachParams:
    """Parameters of :func:`filter_reachable`.

    Parameters
    ----------
    ik : IKParams
        The IK solver's parameters (its ``pregrasp_distance`` is the 10 cm back-off).
    check_pregrasp : bool
        Require the pre-grasp to solve as well (thesis: approach along the grasp axis).
    check_collision : bool
        Reject grasps whose every solution self-collides.
    dead_zone_precheck : bool
        Reject near-vertical grasps deep in the W1 dead zone before the IK (thesis mount).
    dead_zone_margin_deg : float
        How deep inside the dead zone (degrees) the pre-check starts rejecting; the IK decides
        within the margin.
    dead_zone_max_tilt_deg : float
        The pre-check applies to grasps whose approach is within this angle of straight down.
    workspace_box : ((float, float), (float, float), (float, float))
        Box (m, base frame) the tool centre must lie in: x from behind the torso to the front.
    reach_slack : float
        Added to the link-length bound of the arm's reach (m).
    stored_seeds : bool
        Try the nearest solution of the shipped library (:mod:`graspkit.robot.seedlib`) first.
    max_solutions : int
        How many distinct IK solutions to try against self-collision before giving up.
    limits : WristLimits
        Table 3.3's dead zones.

    References
    ----------
    Thesis section 3.2.2.
    """

    ik: IKParams = field(default_factory=lambda: IKParams(n_random_seeds=1))
    check_pregrasp: bool = True
    check_collision: bool = True
    dead_zone_precheck: bool = True
    dead_zone_margin_deg: float = 30.0
    dead_zone_max_tilt_deg: float = 30.0
    workspace_box: tuple = ((-0.20, 1.50), (-1.50, 1.50), (-1.00, 1.20))
    reach_slack: float = 0.0
    stored_seeds: bool = True
    max_solutions: int = 3
    limits: WristLimits = DEFAULT_LIMITS

    def __post_init__(self) -> None:
        if not 0 <= self.dead_zone_margin_deg < 75:
            raise InvalidParameterError(f"dead_zone_margin_deg must be in [0, 75), got {self.dead_zone_margin_deg}")
        if not 0 <= self.dead_zone_max_tilt_deg <= 90:
            raise InvalidParameterError(f"dead_zone_max_tilt_deg must be in [0, 90], got {self.dead_zone_max_tilt_deg}")
        box = np.asarray(self.workspace_box, dtype=float)
        if box.shape != (3, 2) or not (box[:, 0] < box[:, 1]).all():
            raise InvalidParameterError(f"workspace_box must be ((xmin, xmax), (ymin, ymax), (zmin, zmax)), got {self.workspace_box}")
        if self.max_solutions < 1:
            raise InvalidParameterError(f"max_solutions must be >= 1, got {self.max_solutions}")


def _w1_centres(arm: BaxterArm, tool2base: np.ndarray) -> np.ndarray:
    """(M, 3) W1 joint centres: rigidly attached to the tool, whatever W2 does."""
    import pinocchio as pin

    m = arm.model
    w2 = m.getJointId(f"{arm.arm}_w2")
    wrist_frame = m.getFrameId(f"{arm.arm}_wrist")
    wrist_in_joint = np.array(m.frames[wrist_frame].placement.homogeneous)
    w2_in_w1 = np.array(m.jointPlacements[w2].homogeneous)  # W2 joint in the W1 (lower forearm) frame
    # W1 centre in the W2 joint frame: -R^T t of the W2 placement, the same for any W2 angle
    # since it lies on the W2 axis (checked by the tests).
    w1_in_w2 = -w2_in_w1[:3, :3].T @ w2_in_w1[:3, 3]
    tool_in_joint = wrist_in_joint @ arm.mount.wrist2tool
    joint_in_tool = np.linalg.inv(tool_in_joint)
    p = joint_in_tool[:3, :3] @ w1_in_w2 + joint_in_tool[:3, 3]
    del pin
    return tool2base[:, :3, :3] @ p + tool2base[:, :3, 3]


def _reach_bound(arm: BaxterArm) -> float:
    """Largest distance (m) from the shoulder point to the W1 centre allowed by the links."""
    m = arm.model
    s1 = m.getJointId(f"{arm.arm}_s1")
    w1 = m.getJointId(f"{arm.arm}_w1")
    s0_to_s1 = np.linalg.norm(m.jointPlacements[s1].translation[:2])  # horizontal S0 -> S1 offset
    links = sum(np.linalg.norm(m.jointPlacements[j].translation) for j in range(s1 + 1, w1 + 1))
    return float(s0_to_s1 + links)


def workspace_mask(tool2base: Any, arm: str | BaxterArm = "left", mount: Any = None,
                   params: ReachParams | None = None, *, orientation: bool = False) -> np.ndarray:
    """Boolean ``(M,)``: grasps that pass the cheap workspace checks.

    Parameters
    ----------
    tool2base : (M, 4, 4) float
        Grasp poses in the base frame.
    arm, mount
        The arm and its tool mount.
    params : ReachParams, optional
        Gives the work box and the slack.
    orientation : bool
        False: the tool centre lies in the work box and within the arm's reach plus the tool
        (a position-only test).  True: the W1 joint centre, which is rigidly fixed to the tool
        in the grasp's orientation, lies within the links' reach of the shoulder (a necessary
        condition for the IK; it fails for rolls that point the wrist away from the robot).

    References
    ----------
    Thesis section 5.3 ("outside of the workspace").
    """
    a = arm if isinstance(arm, BaxterArm) else load_arm(arm, mount)
    p = params or ReachParams()
    T = check_pose(tool2base, name="tool2base").reshape(-1, 4, 4)
    bound = _reach_bound(a) + p.reach_slack
    if orientation:
        d = np.linalg.norm(_w1_centres(a, T) - a.shoulder, axis=1)
        return d <= bound
    box = np.asarray(p.workspace_box, dtype=float)
    pos = T[:, :3, 3]
    in_box = np.all((pos >= box[:, 0]) & (pos <= box[:, 1]), axis=1)
    w1_to_tool = float(np.linalg.norm(_w1_centres(a, np.eye(4)[None])[0]))
    return in_box & (np.linalg.norm(pos - a.shoulder, axis=1) <= bound + w1_to_tool)


def dead_zone_mask(tool2base: Any, arm: str = "left", mount: Any = None, *, margin_deg: float = 0.0,
                   max_tilt_deg: float = 30.0, limits: WristLimits = DEFAULT_LIMITS) -> np.ndarray:
    """Boolean ``(M,)``: near-vertical grasps whose W1-dial roll is inside the dead zone.

    Always False for the stock mount (W2's 9.5 degree dead zone is absorbed by the other joints).

    References
    ----------
    Thesis section 3.2.2, Table 3.3, Figure 3.13.
    """
    arm = check_arm(arm)
    m = default_mount(arm, mount)
    T = check_pose(tool2base, name="tool2base").reshape(-1, 4, 4)
    if m.kind != "thesis" or not len(T):
        return np.zeros(len(T), dtype=bool)
    down = -T[:, 2, 2]  # cos of the angle between the approach and straight down
    vertical = down >= np.cos(np.radians(max_tilt_deg))
    rho = tool_roll(T, arm, m)
    return vertical & w1_in_dead_zone(rho, limits, margin=np.radians(margin_deg))


def _solve_one(a: BaxterArm, T: np.ndarray, seeds: Any, p: ReachParams) -> tuple[int, Any, str]:
    """IK of a grasp (and pre-grasp), trying seeds until a collision-free pair is found.

    Returns ``(status, (q, q_pre), detail)`` with status 0 = ok, 1 = no IK, 2 = collision.
    """
    import pinocchio as pin

    ik = p.ik
    tgt = pin.SE3(T)
    pre = pin.SE3(pregrasp_pose(T, ik.pregrasp_distance)) if p.check_pregrasp else None
    pre_ik = IKParams(**{**ik.__dict__, "max_iter": max(ik.max_iter // 2, 10)})
    found = 0
    detail = "grasp did not converge"
    collided = ""
    solutions: list[np.ndarray] = []
    for q0 in seeds:
        q, pe, re, _ = _dls(a, tgt, q0, ik, a.lower, a.upper)
        if not (pe < ik.pos_tol and re < ik.rot_tol):
            continue
        if any(np.abs(q - s).max() < 1e-2 for s in solutions):
            continue  # the same solution again
        solutions.append(q)
        q_pre = q
        if pre is not None:
            q_pre, pe2, re2, _ = _dls(a, pre, q, pre_ik, a.lower, a.upper)
            if not (pe2 < ik.pos_tol and re2 < ik.rot_tol):
                detail = "pre-grasp did not converge"
                continue
        found += 1
        if p.check_collision:
            hit = a.self_collision(q) or (pre is not None and a.self_collision(q_pre))
            if hit:
                collided = "; ".join(f"{x}/{y}" for x, y in a.colliding_pairs(q)[:2]) or "pre-grasp"
                if found >= p.max_solutions:
                    break
                continue
        return 0, (q, q_pre), ""
    if found:
        return 2, None, collided
    return 1, None, detail


def grasps_in_base(grasps: Grasps, cloud2base: Any = None) -> np.ndarray:
    """The tool poses of ``grasps`` in the robot's base frame, ``cloud2base @ tool2cloud``.

    Parameters
    ----------
    grasps : Grasps
    cloud2base : (4, 4) float, optional
        Pose of the cloud frame in the base frame; identity by default.

    Returns
    -------
    (M, 4, 4) float

    Raises
    ------
    InvalidParameterError
        If ``grasps`` is not a :class:`~graspkit.grasp.Grasps` or ``cloud2base`` is not one pose.
    """
    if not isinstance(grasps, Grasps):
        raise InvalidParameterError(f"grasps must be a graspkit Grasps, got {type(grasps).__name__}")
    c2b = np.eye(4) if cloud2base is None else check_pose(cloud2base, name="cloud2base")
    if c2b.shape != (4, 4):
        raise InvalidParameterError(f"cloud2base must be one (4, 4) pose, got shape {c2b.shape}")
    return c2b @ grasps.poses if len(grasps) else np.zeros((0, 4, 4))


def filter_reachable(
    grasps: Grasps,
    arm: str = "left",
    *,
    cloud2base: Any = None,
    mount: Any = None,
    params: ReachParams | None = None,
    other_arm_q: Any = None,
    rng: None | int | np.random.Generator = 0,
    robot: str = "baxter",
) -> tuple[Grasps, Grasps]:
    """Split grasps into those Baxter's arm can execute and those it cannot, with reasons.

    Parameters
    ----------
    grasps : Grasps
        ``tool2cloud`` poses from any planner (best first).
    arm : {"left", "right"}
        Left = Pincher, right = vacuum with the thesis mounts.  Ignored by single-arm robots.
    cloud2base : (4, 4) float, optional
        Pose of the cloud frame in the robot's base frame; identity when the grasps already are in it.
    mount : ToolMount, "thesis" or "stock", optional
        Default :func:`~graspkit.robot.baxter.thesis_mount`; for ``robot="ur5"`` a
        :class:`~graspkit.robot.ur.URMount` (default the ``wide`` gripper on the flange).
    params : ReachParams, optional
        For the UR, default :func:`~graspkit.robot.ur_reach.default_ur_params`.
    other_arm_q : (7,) float, optional
        Posture of Baxter's other arm (default tucked).
    rng : None, int or Generator
        For the random IK seeds.
    robot : str
        A name of :data:`~graspkit.robot.arms.ROBOTS`: ``"baxter"`` (default) or ``"ur5"``
        (free wrist, :func:`~graspkit.robot.ur_reach.filter_reachable_ur`; never
        ``"w1_dead_zone"``).

    Returns
    -------
    kept : Grasps
        The reachable grasps in their input order, with ``meta["q"]`` (M, 7) and
        ``meta["q_pregrasp"]`` (M, 7) joint solutions (rad), ``meta["comfort"]`` (see
        :func:`~graspkit.robot.comfort.comfort_score`), ``meta["source_index"]``.
    rejected : Grasps
        The others, in order, with ``meta["reject_reason"]`` (str, one of
        :data:`REJECT_REASONS`), ``meta["reject_detail"]`` and ``meta["source_index"]``.

    Examples
    --------
    >>> kept, rejected = filter_reachable(grasps, "left", cloud2base=cam2base)   # doctest: +SKIP
    >>> rejected.meta["reject_reason"]                                           # doctest: +SKIP
    array(['w1_dead_zone', 'no_ik'], dtype='<U16')

    References
    ----------
    Thesis section 3.2.2, 5.3 ("Grasp not reachable").
    """
    from .._validate import as_rng
    from .arms import check_robot

    if check_robot(robot) != "baxter":
        from .ur_reach import filter_reachable_ur

        if other_arm_q is not None:
            raise InvalidParameterError(f"other_arm_q is Baxter's only, got it for robot {robot!r}")
        return filter_reachable_ur(grasps, check_robot(robot), cloud2base=cloud2base, mount=mount,
                                   params=params, rng=rng)
    T = grasps_in_base(grasps, cloud2base)
    arm = check_arm(arm)
    m = default_mount(arm, mount)
    a = load_arm(arm, m, other_arm_q=other_arm_q)
    p = params or ReachParams()
    gen = as_rng(rng)
    n = len(grasps)

    reason = np.full(n, "", dtype=object)
    detail = np.full(n, "", dtype=object)
    qs = np.full((n, 7), np.nan)
    qpre = np.full((n, 7), np.nan)

    if n:
        ws = workspace_mask(T, a, params=p)
        reason[~ws] = "out_of_workspace"
        detail[~ws] = "beyond the arm's reach or outside the work box"
        todo = ws.copy()
        rho_dead = dead_zone_mask(T, arm, m, margin_deg=0.0, max_tilt_deg=p.dead_zone_max_tilt_deg, limits=p.limits)
        wrist_ok = workspace_mask(T, a, params=p, orientation=True)
        far = todo & ~wrist_ok
        reason[far] = np.where(rho_dead[far], "w1_dead_zone", "no_ik")
        detail[far] = "wrist centre beyond the arm's reach in this orientation"
        todo &= wrist_ok
        if p.dead_zone_precheck:
            deep = todo & dead_zone_mask(T, arm, m, margin_deg=p.dead_zone_margin_deg,
                                         max_tilt_deg=p.dead_zone_max_tilt_deg, limits=p.limits)
            reason[deep] = "w1_dead_zone"
            detail[deep] = "requested roll deep inside the W1 dead zone (pre-check)"
            todo &= ~deep
        idx = np.flatnonzero(todo)
        status, q_sol, q_pre, why = solve_grasps(a, T[idx], p, gen)  # every grasp's descents together
        qs[idx], qpre[idx] = q_sol, q_pre
        for i, st, w in zip(idx, status, why):
            if st == 1:
                dz = bool(rho_dead[i])
                reason[i] = "w1_dead_zone" if dz else "no_ik"
                detail[i] = w + ("; roll in the W1 dead zone" if dz else "")
            elif st == 2:
                reason[i] = "self_collision"
                detail[i] = w

    ok = reason == ""
    src = np.arange(n)
    kept = grasps.take(np.flatnonzero(ok))
    kept.meta.update(q=qs[ok], q_pregrasp=qpre[ok], comfort=comfort_score(qs[ok], arm) if ok.any() else np.zeros(0),
                     source_index=src[ok])
    rejected = grasps.take(np.flatnonzero(~ok))
    rejected.meta.update(reject_reason=reason[~ok].astype(str), reject_detail=detail[~ok].astype(str),
                         source_index=src[~ok])
    counts = {r: int((reason == r).sum()) for r in REJECT_REASONS if (reason == r).any()}
    kept.info = {**grasps.info, "robot": f"baxter {arm} arm, {m.kind} mount", "rejected": counts}
    if not len(kept):
        kept.info["reason"] = "grasp not reachable: " + (", ".join(f"{v} {k}" for k, v in counts.items()) or "no grasp")
    rejected.info = {**grasps.info, "robot": kept.info["robot"], "rejected": counts}
    return kept, rejected


def reach_report(rejected: Grasps, total: int | None = None) -> dict[str, int]:
    """Counts of rejections per reason (all of :data:`REJECT_REASONS`, zeros included)."""
    reasons = rejected.meta.get("reject_reason", np.zeros(0, dtype=str))
    out = {r: int(np.sum(reasons == r)) for r in REJECT_REASONS}
    if total is not None:
        out["kept"] = int(total) - len(rejected)
    return out
