"""The roll dial: the roll of a grasp as Baxter's roll joint reads it.

A roll is measured from a reference ``R_0`` (Figure 3.13: "R_0 represents the zero degrees of
roll"): a frame with z = the approach and x = a horizontal direction fixed by the azimuth of the
grasp seen from the arm's shoulder, so that the roll ``rho`` (rotation of the tool's x axis from
``R_0``'s, on the roll joint's dial) reads like the joint angle.  The dial's offsets in
:data:`ROLL_DIAL` were measured with the IK (:func:`graspkit.robot.roll.calibrate_roll_dial`).
Both the roll compensation (:mod:`.roll`) and the reachability filter (:mod:`.reach`) read it.

References
----------
Thesis section 3.2.2 (Figure 3.13), Table 3.3.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..transforms import check_pose, rot_z

__all__ = ["ROLL_DIAL", "roll_reference", "tool_roll", "set_roll"]

#: ``(kind, arm) -> (sign, offset_deg)``: the roll on the roll joint's dial is
#: ``rho = sign * (yaw - azimuth) - offset`` for a top-down grasp whose tool x has heading
#: ``yaw`` and that lies at ``azimuth`` from the shoulder.  Measured with
#: :func:`~graspkit.robot.roll.calibrate_roll_dial` over the ARC'17 tote: thesis mount, the centre of the reachable
#: roll arc maps to the middle of W1's [-90, 120] degree range; stock mount, ``rho`` follows W2
#: on its main branch (the arm's redundancy gives a second branch about 145 degrees away, and
#: W2's 9.5 degree dead zone never binds, so the stock dial is informative only).
ROLL_DIAL: dict[tuple[str, str], tuple[float, float]] = {
    ("thesis", "left"): (1.0, 74.0),
    ("thesis", "right"): (-1.0, 82.0),
    ("stock", "left"): (-1.0, 95.0),
    ("stock", "right"): (-1.0, 85.0),
}


def _mount_and_dial(arm: str, mount: Any) -> tuple[Any, float, float, np.ndarray]:
    from .baxter import SHOULDER, check_arm, default_mount

    arm = check_arm(arm)
    m = default_mount(arm, mount)
    sign, offset = ROLL_DIAL[(m.kind, arm)]
    return m, sign, np.radians(offset), SHOULDER[arm]


def roll_reference(tool2base: Any, arm: str = "left", mount: Any = None) -> np.ndarray:
    """The zero-roll frames ``R_0`` of grasps (Figure 3.13), ``(M, 3, 3)``.

    z = the grasp's approach; x = the horizontal direction at ``azimuth + sign * offset``
    (:data:`ROLL_DIAL`) made perpendicular to the approach.

    Parameters
    ----------
    tool2base : (M, 4, 4) or (4, 4) float
        Grasp poses in the robot base frame.
    arm : {"left", "right"}
    mount : ToolMount, "thesis" or "stock", optional

    References
    ----------
    Thesis section 3.2.2, Figure 3.13.
    """
    T = check_pose(tool2base, name="tool2base").reshape(-1, 4, 4)
    _, sign, offset, shoulder = _mount_and_dial(arm, mount)
    p = T[:, :3, 3]
    z = T[:, :3, 2]
    az = np.arctan2(p[:, 1] - shoulder[1], p[:, 0] - shoulder[0])
    h = az + sign * offset
    x0 = np.stack([np.cos(h), np.sin(h), np.zeros_like(h)], axis=1)
    x0 = x0 - np.sum(x0 * z, axis=1, keepdims=True) * z
    n = np.linalg.norm(x0, axis=1, keepdims=True)
    alt = np.cross(z, [0.0, 0.0, 1.0])  # approach along x0: use the horizontal perpendicular
    alt_n = np.linalg.norm(alt, axis=1, keepdims=True)
    alt = np.where(alt_n > 1e-9, alt / np.maximum(alt_n, 1e-300), [1.0, 0.0, 0.0])
    x0 = np.where(n > 1e-6, x0 / np.maximum(n, 1e-300), alt)
    y0 = np.cross(z, x0)
    return np.stack([x0, y0, z], axis=-1)


def tool_roll(tool2base: Any, arm: str = "left", mount: Any = None) -> np.ndarray:
    """Roll ``rho`` (rad, in ``[-pi, pi)``) of grasps on the roll joint's dial.

    ``rho`` is the rotation of the tool x axis away from :func:`roll_reference`'s, signed like
    the roll joint (W1 for the thesis mount, W2 for the stock mount).  For the thesis mount the
    Table 3.3 dead zone is ``rho`` in (120, 270) degrees (:func:`~graspkit.robot.limits.roll_in_dead_zone`).

    References
    ----------
    Thesis section 3.2.2, Figure 3.13.
    """
    T = check_pose(tool2base, name="tool2base").reshape(-1, 4, 4)
    R0 = roll_reference(T, arm, mount)
    _, sign, _, _ = _mount_and_dial(arm, mount)
    x = T[:, :3, 0]
    # angle about the approach z from x0 to x; the dial turns the other way round (about up)
    phi = np.arctan2(np.sum(x * R0[:, :, 1], axis=1), np.sum(x * R0[:, :, 0], axis=1))
    rho = -sign * phi
    return np.mod(rho + np.pi, 2 * np.pi) - np.pi


def set_roll(poses: Any, delta_rho: Any, arm: str = "left", mount: Any = None) -> np.ndarray:
    """Turn poses about their own approach so that their dial roll changes by ``delta_rho`` (rad).

    The rotation is about the tool's own z axis, so it is the same in any frame:
    ``pose @ R_z(-sign * delta_rho)``.
    """
    P = check_pose(poses, name="poses").reshape(-1, 4, 4)
    _, sign, _, _ = _mount_and_dial(arm, mount)
    d = np.broadcast_to(np.asarray(delta_rho, dtype=np.float64), (len(P),))
    out = P.copy()
    out[:, :3, :3] = P[:, :3, :3] @ rot_z(-sign * d)
    return out
