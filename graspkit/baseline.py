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
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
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
    rng : None, int or Generator
        Seeds the pose perturbations of ``p_success``.
    obstacles, imprecision, rank, mass, soft
        The robust keywords of :func:`graspkit.plan_grasps`: the one grasp is dropped when its
        swept tool hits ``obstacles``, and gets ``meta["p_success"]``.
    **params
        None are accepted: the baseline has no parameters.

    Raises
    ------
    InvalidParameterError
        For any keyword parameter.
    """
    if params:
        raise InvalidParameterError(f"unknown centroid parameter(s) {sorted(params)}; the centroid baseline "
                                    "takes none (valid: gripper, up, rng, obstacles, imprecision, rank, mass, soft)")
    from ._validate import as_rng, check_up
    from .robust.options import finish_pool, robust_options

    opts = robust_options(obstacles, imprecision, rank, mass, soft)
    pts = as_points(points)
    u = check_up(up)
    c = pts.mean(axis=0)
    h = pts @ u
    lateral = np.linalg.norm((pts - c) - np.outer((pts - c) @ u, u), axis=1)
    near = lateral <= max(gripper.cup_radius, 0.0175)
    top = h[near].max() if near.any() else h.max()
    pos = c + (top - c @ u) * u
    R = frame_from_approach(-u)
    g = Grasps.from_poses(pose_from_rt(R, pos)[None], [1.0], method="centroid", gripper=gripper.name)
    return finish_pool(g, pts, gripper, opts, up=u, rng=as_rng(rng), max_grasps=1, soft=bool(opts.soft))
