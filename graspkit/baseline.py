"""A trivial baseline planner: suction at the segment's centroid, straight down.

It is the reference the evaluation compares real planners against.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .cloud.types import PointsLike, as_points
from .errors import InvalidParameterError
from .grasp import Grasps
from .grippers import GripperSpec, VACUUM
from .transforms import frame_from_approach, pose_from_rt

__all__ = ["plan_centroid"]


def plan_centroid(
    points: PointsLike,
    *,
    gripper: GripperSpec = VACUUM,
    up: Any = (0.0, 0.0, 1.0),
    rng: Any = None,
    **params: Any,
) -> Grasps:
    """One grasp above the centroid, on the highest point within a cup radius, approaching along ``-up``.

    Parameters
    ----------
    points : (N, 3) float
        Object segment, metres.
    gripper : GripperSpec
        Any gripper; the pose is the same.
    up : (3,) float
        Direction against gravity.
    **params
        None are accepted: the baseline has no parameters.

    Raises
    ------
    InvalidParameterError
        For any keyword parameter.
    """
    if params:
        raise InvalidParameterError(f"unknown centroid parameter(s) {sorted(params)}; the centroid baseline "
                                    "takes none (valid: gripper, up, rng)")
    pts = as_points(points)
    from ._validate import check_up

    u = check_up(up)
    c = pts.mean(axis=0)
    h = pts @ u
    lateral = np.linalg.norm((pts - c) - np.outer((pts - c) @ u, u), axis=1)
    near = lateral <= max(gripper.cup_radius, 0.0175)
    top = h[near].max() if near.any() else h.max()
    pos = c + (top - c @ u) * u
    R = frame_from_approach(-u)
    return Grasps.from_poses(pose_from_rt(R, pos)[None], [1.0], method="centroid", gripper=gripper.name)
