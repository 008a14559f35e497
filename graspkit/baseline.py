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

__all__ = ["plan_centroid", "MIN_POINTS", "MIN_EXTENT"]

#: Fewest distinct points (0.1 mm grid) and smallest extent (m) the baseline plans on.
MIN_POINTS, MIN_EXTENT = 3, 0.001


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

    Returns
    -------
    Grasps
        One grasp; empty, with ``info["reason"]``, for a cloud with fewer than
        :data:`MIN_POINTS` = 3 distinct points (on a 0.1 mm grid: repeated rows count once) or
        less than :data:`MIN_EXTENT` = 1 mm across (no surface to place a cup on).

    Raises
    ------
    InvalidParameterError
        For any keyword parameter.
    InvalidCloudError, EmptyCloudError
        Points that are not an ``(N, 3)`` array (or hold ``inf`` or coordinates beyond the
        sanity bound), or none finite.
    """
    if params:
        raise InvalidParameterError(f"unknown centroid parameter(s) {sorted(params)}; the centroid baseline "
                                    "takes none (valid: gripper, up, rng, obstacles, imprecision, rank, mass, soft)")
    from ._validate import as_rng, check_up, support_reason
    from .robust.options import finish_pool, robust_options

    opts = robust_options(obstacles, imprecision, rank, mass, soft)
    pts = as_points(points)
    u = check_up(up)
    reason = support_reason(pts, min_points=MIN_POINTS, min_extent=MIN_EXTENT, planner="the centroid baseline")
    if reason is not None:
        return Grasps.empty(reason, method="centroid", gripper=gripper.name, n_points=len(pts))
    c = pts.mean(axis=0)
    h = pts @ u
    lateral = np.linalg.norm((pts - c) - np.outer((pts - c) @ u, u), axis=1)
    near = lateral <= max(gripper.cup_radius, 0.0175)
    top = h[near].max() if near.any() else h.max()
    pos = c + (top - c @ u) * u
    R = frame_from_approach(-u)
    g = Grasps.from_poses(pose_from_rt(R, pos)[None], [1.0], method="centroid", gripper=gripper.name)
    return finish_pool(g, pts, gripper, opts, up=u, rng=as_rng(rng), max_grasps=1, soft=bool(opts.soft))
