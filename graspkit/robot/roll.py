"""Wrist-roll compensation: the thesis's Algorithm 1 and a general symmetric-gripper version.

**Algorithm 1** (:func:`compensate_roll_thesis`) works on a quaternion exactly as written in
section 3.2.3: the quaternion becomes an axis and an angle (Eqs. 3.15-3.16),

    a = (q_x, q_y, q_z) / ||(q_x, q_y, q_z)||,   theta = atan2(||(q_x, q_y, q_z)||, q_w),

then ``if |pi/2 - theta| < pi/9: theta -= pi/2; elif theta < pi/2: theta += pi/2; else: theta -= pi/2``,
and back to a quaternion for the rotation by ``theta'`` about the same axis,
``q' = cos(theta'/2) + a sin(theta'/2)`` (section 3.1.3, Eq. 3.12; for ``a = z`` this is
``R_z(theta')`` of Eq. 3.11).  Eq. 3.16's ``theta`` is half the rotation angle, so as written a
roll of ``2 theta`` comes back as a roll of ``theta'``; ``angle="rotation"`` runs the branches on
the full rotation angle instead.

**The roll dial.**  To apply it to grasps, a roll must be measured from a reference ``R_0``
(Figure 3.13: "R_0 represents the zero degrees of roll").  Here ``R_0`` is a frame with z = the
approach and x = a horizontal direction fixed by the azimuth of the grasp seen from the arm's
shoulder, so that the roll ``rho`` (rotation of the tool's x axis from ``R_0``'s, on the roll
joint's dial) reads like the joint angle: with the thesis mount, top-down grasps reach
``rho`` in ``[-90, 120]`` degrees and hit the W1 dead zone (120, 270) of Table 3.3 otherwise.
The dial (:mod:`.dial`) has offsets in :data:`ROLL_DIAL` measured with the IK
(:func:`calibrate_roll_dial`).  The thesis's Algorithm 1 is then applied to the quaternion of
``R_0^T R`` (a pure rotation about the approach).

**General compensation** (:func:`compensate_roll`): the Pincher looks the same after a 180 degree
roll, the suction cup after any roll (``GripperSpec.symmetry_deg``).  Of the equivalent rolls,
the one inside the roll joint's limits and closest to the tuck-arms posture is chosen;
optionally the IK decides among the candidates.

References
----------
Thesis section 3.2.3 (Eqs. 3.15-3.16, Algorithm 1), 3.1.3 (Eqs. 3.9-3.13), 3.2.2 (Figure 3.13).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..grasp import Grasps
from ..grippers import get_gripper
from ..transforms import check_pose, matrix_from_quat_xyzw, quat_xyzw_from_matrix, rot_z
from .dial import ROLL_DIAL, roll_reference, set_roll, tool_roll
from .limits import DEFAULT_LIMITS, WristLimits

__all__ = [
    "axis_angle_thesis",
    "compensate_theta_thesis",
    "compensate_roll_thesis",
    "ROLL_DIAL",
    "RollParams",
    "roll_reference",
    "tool_roll",
    "set_roll",
    "compensate_roll",
    "calibrate_roll_dial",
]


# --------------------------------------------------------------------------------------------
# Algorithm 1, exactly as written
# --------------------------------------------------------------------------------------------
def axis_angle_thesis(quat_xyzw: Any) -> tuple[np.ndarray, np.ndarray]:
    """Axis and angle of quaternions, Eqs. 3.15-3.16.

    Parameters
    ----------
    quat_xyzw : (..., 4) float
        Quaternions in x, y, z, w order (normalised here).

    Returns
    -------
    axis : (..., 3) float
        ``(q_x, q_y, q_z) / ||(q_x, q_y, q_z)||``; ``(0, 0, 1)`` for the identity.
    theta : (...,) float
        ``atan2(||(q_x, q_y, q_z)||, q_w)`` in ``[0, pi]`` (rad).

    Notes
    -----
    Eq. 3.16 gives half the rotation angle of ``q`` (the rotation angle is ``2 theta``); the
    thesis calls ``theta`` the roll and Algorithm 1 works on it as it is.

    References
    ----------
    Thesis section 3.2.3, Eqs. 3.15 and 3.16.
    """
    q = np.asarray(quat_xyzw, dtype=np.float64)
    if q.shape[-1:] != (4,) or not np.isfinite(q).all():
        raise InvalidParameterError(f"quat_xyzw must be finite with shape (..., 4), got {q.shape}")
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if (n < 1e-12).any():
        raise InvalidParameterError("quat_xyzw must be non-zero")
    q = q / n
    v = q[..., :3]
    s = np.linalg.norm(v, axis=-1)
    axis = np.where(s[..., None] > 1e-12, v / np.maximum(s, 1e-300)[..., None], [0.0, 0.0, 1.0])
    theta = np.arctan2(s, q[..., 3])
    return axis, theta


def compensate_theta_thesis(theta: Any) -> np.ndarray:
    """The three branches of Algorithm 1 on ``theta`` (rad), vectorised.

    ``if |pi/2 - theta| < pi/9: theta - pi/2; elif theta < pi/2: theta + pi/2; else: theta - pi/2``.

    References
    ----------
    Thesis section 3.2.3, Algorithm 1.
    """
    t = np.asarray(theta, dtype=np.float64)
    near = np.abs(np.pi / 2 - t) < np.pi / 9
    return np.where(near, t - np.pi / 2, np.where(t < np.pi / 2, t + np.pi / 2, t - np.pi / 2))


def compensate_roll_thesis(quat_xyzw: Any, *, angle: str = "eq_3_16") -> np.ndarray:
    """Algorithm 1 of the thesis: wrist-roll compensation of a quaternion.

    Parameters
    ----------
    quat_xyzw : (4,) or (..., 4) float
        Grasp orientations, x, y, z, w order.
    angle : {"eq_3_16", "rotation"}
        ``"eq_3_16"`` (default, exactly as written): ``theta = atan2(||v||, q_w)`` of Eq. 3.16,
        which is *half* the quaternion's rotation angle, then the branches, then the rotation
        by ``theta'`` about ``a`` (section 3.1.3).  ``"rotation"``: the same with
        ``theta = 2 atan2(||v||, q_w)``, the rotation angle the text calls "the roll" (wrapped
        to ``[0, pi]`` with the axis flipped as needed).

    Returns
    -------
    (..., 4) float
        ``cos(theta'/2) + a sin(theta'/2)``: the rotation by ``theta'`` about ``a``, where
        ``a, theta`` come from Eqs. 3.15-3.16 and ``theta'`` from the three branches; x, y, z, w
        order, unit norm, ``w > 0``.

    Examples
    --------
    A quarter turn about z has ``theta = pi/4`` by Eq. 3.16 (second branch: ``+ pi/2``), so it
    comes back as a rotation by ``3 pi/4``:

    >>> import numpy as np
    >>> q = np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    >>> np.round(compensate_roll_thesis(q), 4)
    array([0.    , 0.    , 0.9239, 0.3827])
    >>> np.round(compensate_roll_thesis(q, angle="rotation"), 4)  # pi/2 -> 0 (first branch)
    array([0., 0., 0., 1.])

    References
    ----------
    Thesis section 3.2.3 (Eqs. 3.15-3.16, Algorithm 1), section 3.1.3 (Eqs. 3.9-3.12).
    """
    axis, theta = axis_angle_thesis(quat_xyzw)
    if angle == "rotation":
        theta = 2 * theta  # in [0, 2 pi]; fold into [0, pi] about the opposite axis
        flip = theta > np.pi
        theta = np.where(flip, 2 * np.pi - theta, theta)
        axis = np.where(flip[..., None], -axis, axis)
    elif angle != "eq_3_16":
        raise InvalidParameterError(f"angle must be 'eq_3_16' or 'rotation', got {angle!r}")
    t2 = compensate_theta_thesis(theta)
    return np.concatenate([axis * np.sin(t2 / 2)[..., None], np.cos(t2 / 2)[..., None]], axis=-1)


# --------------------------------------------------------------------------------------------
# General compensation
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RollParams:
    """Parameters of :func:`compensate_roll`.

    Parameters
    ----------
    limit_margin_deg : float
        Keep this far inside the roll joint's reachable interval (degrees).
    preferred_roll : float or None
        Dial roll to aim for (rad); default the roll joint's angle in the tuck-arms posture
        (W1 = 0.01 rad, W2 = 0).
    suction_step_deg : float
        Spacing of the candidate rolls tried with the IK for an any-roll (suction) gripper.
    max_ik_candidates : int
        How many candidate rolls the IK checks per grasp (``check_ik=True``).
    limits : WristLimits
        The Table 3.3 dead zones.

    References
    ----------
    Thesis section 3.2.3.
    """

    limit_margin_deg: float = 10.0
    preferred_roll: float | None = None
    suction_step_deg: float = 30.0
    max_ik_candidates: int = 3
    limits: WristLimits = DEFAULT_LIMITS

    def __post_init__(self) -> None:
        if not 0 <= self.limit_margin_deg < 90:
            raise InvalidParameterError(f"limit_margin_deg must be in [0, 90), got {self.limit_margin_deg}")
        if not 0 < self.suction_step_deg <= 180:
            raise InvalidParameterError(f"suction_step_deg must be in (0, 180], got {self.suction_step_deg}")
        if self.max_ik_candidates < 1:
            raise InvalidParameterError(f"max_ik_candidates must be >= 1, got {self.max_ik_candidates}")


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def _interval(kind: str, p: RollParams) -> tuple[float, float]:
    lo, hi = p.limits.w1_interval() if kind == "thesis" else p.limits.w2_interval()
    m = np.radians(p.limit_margin_deg)
    return lo + m, hi - m


def _candidates(rho: np.ndarray, symmetry_deg: float, lo: float, hi: float, pref: float,
                step_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Candidate dial rolls ``(M, K)`` (equivalent by symmetry) and their cost (inf outside)."""
    if symmetry_deg <= 0 or symmetry_deg >= 360:
        if symmetry_deg <= 0:  # any roll: the preferred roll, then a fan around it
            k = np.arange(int(np.ceil(180 / step_deg)) + 1)
            offs = np.radians(step_deg) * np.concatenate([[0], np.repeat(k[1:], 2) * np.tile([1, -1], len(k) - 1)])
            cand = np.broadcast_to(pref + offs, (len(rho), len(offs))).copy()
        else:  # no symmetry: only the roll itself
            cand = rho[:, None].copy()
    else:
        n = int(round(360.0 / symmetry_deg))
        cand = rho[:, None] + np.radians(symmetry_deg) * np.arange(n)[None, :]
    cand = _wrap(cand)
    inside = (cand >= lo) & (cand <= hi)
    cost = np.where(inside, np.abs(_wrap(cand - pref)), np.inf)
    return cand, cost


def compensate_roll(
    grasps: Grasps,
    arm: str = "left",
    *,
    cloud2base: Any = None,
    mount: Any = None,
    gripper: Any = None,
    method: str = "general",
    check_ik: bool = False,
    params: RollParams | None = None,
    thesis_angle: str = "eq_3_16",
) -> Grasps:
    """Re-roll grasps so the wrist can execute them.

    Parameters
    ----------
    grasps : Grasps
        ``tool2cloud`` poses from any planner.
    arm : {"left", "right"}
        The arm that will execute them (left = Pincher, right = vacuum in the thesis).
    cloud2base : (4, 4) float, optional
        Pose of the cloud frame in the robot base (identity by default).
    mount : ToolMount, "thesis" or "stock", optional
        The tool mount (default the thesis mount).
    gripper : str or GripperSpec, optional
        Gives the symmetry (``symmetry_deg``: 180 Pincher, 0 = any roll for suction); default
        ``grasps.gripper``, else the mount's gripper.
    method : {"general", "thesis"}
        ``"general"``: the equivalent roll inside the limits closest to the tuck-arms roll.
        ``"thesis"``: Algorithm 1 on each grasp's orientation relative to ``R_0``.  Note that
        Algorithm 1 turns the tool by +-90 degrees, which changes a two-finger grasp's closing
        direction.
    check_ik : bool
        General method only: let the IK (grasp and pre-grasp, self-collision) pick among up to
        ``params.max_ik_candidates`` candidates, preferring the most comfortable solution.
    params : RollParams, optional
    thesis_angle : {"eq_3_16", "rotation"}
        Which angle Algorithm 1 works on (see :func:`compensate_roll_thesis`).

    Returns
    -------
    Grasps
        Same order, scores and widths; rotated poses.  ``meta["roll_before"]`` and
        ``meta["roll"]`` hold the dial rolls (rad), ``meta["roll_changed"]`` whether a grasp
        was turned.

    References
    ----------
    Thesis section 3.2.3, Algorithm 1.
    """
    from .baxter import check_arm, default_mount

    if not isinstance(grasps, Grasps):
        raise InvalidParameterError(f"grasps must be a graspkit Grasps, got {type(grasps).__name__}")
    arm = check_arm(arm)
    m = default_mount(arm, mount)
    p = params or RollParams()
    if method not in ("general", "thesis"):
        raise InvalidParameterError(f"method must be 'general' or 'thesis', got {method!r}")
    if not len(grasps):
        return grasps.take(slice(None))
    c2b = np.eye(4) if cloud2base is None else check_pose(cloud2base, name="cloud2base")
    base_poses = c2b @ grasps.poses
    rho = tool_roll(base_poses, arm, m)

    if method == "thesis":
        R0 = roll_reference(base_poses, arm, m)
        rel = np.swapaxes(R0, 1, 2) @ base_poses[:, :3, :3]
        rel2 = matrix_from_quat_xyzw(compensate_roll_thesis(quat_xyzw_from_matrix(rel), angle=thesis_angle))
        new_base = base_poses.copy()
        new_base[:, :3, :3] = R0 @ rel2
        new = np.linalg.solve(c2b, new_base) if cloud2base is not None else new_base
        new[:, 3, :] = [0.0, 0.0, 0.0, 1.0]
        rho2 = tool_roll(new_base, arm, m)
        out = grasps.take(slice(None))
        out.poses = new
        out.meta.update(roll_before=rho, roll=rho2, roll_changed=np.abs(_wrap(rho2 - rho)) > 1e-9)
        out.info = {**grasps.info, "roll_compensation": "thesis"}
        return out

    gname = gripper if gripper is not None else (grasps.gripper or m.gripper)
    try:
        spec = get_gripper(gname)
    except Exception:  # a combined name such as "pincher+vacuum": fall back to the mount's tool
        spec = m.spec
    lo, hi = _interval(m.kind, p)
    from .baxter import TUCK_Q

    pref = float(TUCK_Q[arm][m.roll_joint]) if p.preferred_roll is None else float(p.preferred_roll)
    cand, cost = _candidates(rho, spec.symmetry_deg, lo, hi, pref, p.suction_step_deg)
    order = np.argsort(cost, axis=1, kind="stable")
    best = order[:, 0]
    rows = np.arange(len(rho))
    none_inside = ~np.isfinite(cost[rows, best])
    chosen = np.where(none_inside, rho, cand[rows, best])

    if check_ik:
        from .reach import ReachParams, filter_reachable

        # the IK may use the whole range: candidates within the limits, no margin
        lo0, hi0 = _interval(m.kind, RollParams(limit_margin_deg=0.0, limits=p.limits))
        cand, cost = _candidates(rho, spec.symmetry_deg, lo0, hi0, pref, p.suction_step_deg)
        order = np.argsort(cost, axis=1, kind="stable")
        k_max = min(p.max_ik_candidates, cand.shape[1])
        tried = np.zeros(len(rho), dtype=bool)
        for k in range(k_max):  # loop over candidate ranks (a few), each batch vectorised
            idx = order[:, k]
            valid = np.isfinite(cost[rows, idx]) & ~tried
            if not valid.any():
                continue
            sel = np.flatnonzero(valid)
            trial = Grasps(set_roll(grasps.poses[sel], cand[sel, idx[sel]] - rho[sel], arm, m))
            kept, _ = filter_reachable(trial, arm, cloud2base=c2b, mount=m, params=ReachParams())
            ok_local = kept.meta["source_index"] if len(kept) else np.zeros(0, dtype=int)
            ok = sel[np.asarray(ok_local, dtype=int)]
            chosen[ok] = cand[ok, idx[ok]]
            tried[ok] = True

    delta = _wrap(chosen - rho)
    out = grasps.take(slice(None))
    out.poses = set_roll(grasps.poses, delta, arm, m)
    out.meta.update(roll_before=rho, roll=_wrap(rho + delta), roll_changed=np.abs(delta) > 1e-9)
    out.info = {**grasps.info, "roll_compensation": "general"}
    return out


def calibrate_roll_dial(arm: str = "left", mount: Any = None, positions: Any = None,
                        step_deg: float = 15.0) -> tuple[float, float]:
    """Measure the dial offset of :data:`ROLL_DIAL` with the IK (top-down grasps).

    For each position (base frame), top-down grasps at every ``step_deg`` of heading are solved
    from the tuck-arms seed.  Thesis mount: the circular mean of the reachable headings minus the
    azimuth is mapped to the middle of W1's range.  Stock mount: ``rho`` is fitted to W2.

    Returns
    -------
    sign, offset_deg : float
        As in :data:`ROLL_DIAL`.
    """
    from .baxter import check_arm, default_mount, load_arm
    from .ik import IKParams, solve_ik
    from ..transforms import pose_from_rt, rot_x

    arm = check_arm(arm)
    m = default_mount(arm, mount)
    a = load_arm(arm, m)
    pts = np.array([[0.70, 0.0, -0.25], [0.80, 0.1 if arm == "left" else -0.1, -0.20]]) \
        if positions is None else np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    sign, _ = ROLL_DIAL[(m.kind, arm)]
    yaws = np.radians(np.arange(0.0, 360.0, step_deg))
    samples = []
    ikp = IKParams(n_random_seeds=0)
    for pt in pts:  # a handful of calibration points
        az = np.arctan2(pt[1] - a.shoulder[1], pt[0] - a.shoulder[0])
        res = [solve_ik(pose_from_rt(rot_z(y) @ rot_x(np.pi), pt), a, params=ikp) for y in yaws]
        ok = np.array([r.success for r in res])
        if m.kind == "thesis":
            if ok.any() and not ok.all():
                centre = np.angle(np.exp(1j * sign * (yaws[ok] - az)).mean())
                lo, hi = DEFAULT_LIMITS.w1_interval()
                samples.append(centre - (lo + hi) / 2)
        else:
            w2 = np.array([r.q[6] for r in res])[ok]
            samples.extend(list(_wrap(sign * (yaws[ok] - az) - w2)))
    if not samples:
        raise InvalidParameterError("no calibration position gave a usable roll arc; pass other positions")
    s = np.asarray(samples)
    if m.kind == "stock":  # keep the main branch: the samples within 20 degrees of the densest one
        close = np.abs(_wrap(s[:, None] - s[None, :])) < np.radians(20)
        s = s[close[np.argmax(close.sum(axis=1))]]
    off = np.angle(np.exp(1j * s).mean())
    return float(sign), float(np.degrees(off))
