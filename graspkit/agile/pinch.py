"""AGILE's fallback when no hand clears: a top-down pinch into the item, the thesis's soft-item practice.

Antipodal hands need a gap beside the item for each finger.  A cloth, a glove or a bag lying in a
tote leaves none: every hand's finger lands on the item, and the tilted ones sweep through the
walls.  The thesis picked such items with the Pincher from above, the fingertips sent into the
material (section 5.2).  When the hand search leaves no grasp, :func:`pinch_grasps` returns those
pinches: :func:`graspkit.robust.soft_pinch` maps the item's top and, spot by spot, the depth at
which the tips most likely end inside the material and above the support under the arm's
imprecision; the spots become top-down grasps (approach ``-up``, fully open), best first.

References
----------
Thesis sections 5.2 (CNA with the Pincher on cloth and gloves) and 4.1.3 (picks from a tote).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..grasp import Grasps
from ..grippers import GripperSpec
from ..robust import soft_pinch
from ..transforms import orthonormal_axis

__all__ = ["pinch_grasps", "support_height"]


def support_height(points: np.ndarray, obstacles: np.ndarray | None, up: np.ndarray) -> float | None:
    """Height along ``up`` of the support under the item: the median of the obstacle points inside
    the item's footprint (grown by 1 cm) and no higher than 5 mm above its lowest point; None
    without such points (the soft pinch model then takes the segment's lowest points)."""
    if obstacles is None or not len(obstacles):
        return None
    from .topdown import horizontal_basis

    u1, u2 = horizontal_basis(up)
    proj = np.column_stack([points @ u1, points @ u2])
    lo, hi = proj.min(0) - 0.01, proj.max(0) + 0.01
    obs = np.asarray(obstacles, dtype=np.float64)
    op = np.column_stack([obs @ u1, obs @ u2])
    h = obs @ up
    under = np.all((op >= lo) & (op <= hi), axis=1) & (h <= (points @ up).min() + 0.005)
    return float(np.median(h[under])) if under.any() else None


def pinch_grasps(points: np.ndarray, gripper: GripperSpec, *, up: np.ndarray, imprecision: Any,
                 rng: np.random.Generator, max_grasps: int, reason: str,
                 floor_height: float | None = None) -> Grasps:
    """Top-down pinch grasps on ``points`` (m), at most ``max_grasps``, best spot first.

    Parameters
    ----------
    points : (N, 3) float
        The item's segment (m).
    gripper : GripperSpec
        A parallel gripper.
    up : (3,) float
        Unit direction against gravity.
    imprecision : (float, float)
        RMS position (m) and rotation (deg) error the spots are chosen for.
    rng : Generator
        Seeds the perturbations.
    max_grasps : int
    reason : str
        Why the hand search left nothing (kept in ``info["fallback_reason"]``).
    floor_height : float, optional
        Height of the support along ``up`` (m; :func:`support_height` reads it from the
        obstacles); None: the segment's lowest points.

    Returns
    -------
    Grasps
        Scores are the spots' pinch chance scaled into [0, 0.01] (below every hand's sigmoid
        score); ``widths`` the full opening; ``meta`` as for AGILE's hands (``handle_id`` -1,
        ``svm_value`` NaN, ``antipodal`` 0, ``sample`` -1) plus ``pinch_depth`` (m);
        ``info["fallback"] = "pinch"``.
    """
    sp = soft_pinch(points, gripper, up=up, imprecision=imprecision, rng=rng,
                    floor_height=floor_height)
    n = min(len(sp.positions), int(max_grasps))
    u = np.asarray(up, dtype=np.float64)
    e1 = orthonormal_axis(u)
    rot = np.stack([e1, np.cross(-u, e1), -u], axis=1)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = rot
    poses[:, :3, 3] = sp.positions[:n]
    minus = np.full(n, -1, dtype=np.int64)
    meta = {"handle_id": minus, "n_inliers": np.ones(n, dtype=np.int64), "svm_value": np.full(n, np.nan),
            "antipodal": np.zeros(n, dtype=np.int64), "sample": minus, "member_of_handle": minus,
            "pinch_depth": sp.depth[:n]}
    return Grasps.from_poses(poses, 0.01 * sp.p_success[:n], np.full(n, gripper.max_opening), method="agile",
                             gripper=gripper.name, meta=meta, info={"fallback": "pinch", "fallback_reason": reason})
