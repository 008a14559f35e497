"""Clutter mode's clearance test: no cloud point and no tote wall in the tool's swept volume."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..grippers import GripperSpec
from .._validate import check_up
from .clutter_params import ClutterParams

__all__ = ["clearance_mask"]


def clearance_mask(poses: np.ndarray, gripper: GripperSpec, obstacles: np.ndarray, *, up: Any = (0.0, 0.0, 1.0),
                   params: ClutterParams | None = None, chunk: int = 64) -> np.ndarray:
    """Which grasps have a free path in: no cloud point and no tote wall in the tool's swept volume.

    Parameters
    ----------
    poses : (M, 4, 4) float
        Tool poses in the cloud frame (z = approach, x = closing).
    gripper : GripperSpec
    obstacles : (P, 3) float
        Points that may be in the way (the voxelised foreground of the tote).
    up : (3,) float
    params : ClutterParams, optional
        Tote geometry, ``clearance_margin`` and ``approach_distance``.
    chunk : int
        Poses per vectorised block (bounds memory; the result does not depend on it).

    Returns
    -------
    (M,) bool
        True where the path is free.

    Notes
    -----
    The swept volume runs from the TCP back along ``-z`` for ``approach_distance + tool_length``.
    The cup and its shaft are a cylinder of the cup's radius; points less than 1 cm behind the
    lip's plane are taken to be the item's own surface.  A parallel gripper sweeps its two finger boxes,
    ``finger_thickness`` wide beside a fully open hand and ``finger_depth`` deep, down to the
    fingertips.  The walls: the tool axis below the tote's rim must stay the tool's radius inside
    the inner box.
    """
    params = params or ClutterParams()
    upv = check_up(up)
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    m = len(P)
    ok = np.ones(m, dtype=bool)
    if m == 0:
        return ok
    reach = params.approach_distance + max(gripper.tool_length, gripper.finger_length)
    pad = params.clearance_margin
    if gripper.is_suction:
        radius = gripper.cup_outer_diameter / 2 + pad
    else:
        radius = gripper.max_opening / 2 + gripper.finger_thickness + pad
    # tote walls along the tool axis
    if params.background != "none":
        east, north = params.tote.axes(upv)
        steps = np.linspace(0.0, reach, 21)
        axis = P[:, None, :3, 3] - steps[None, :, None] * P[:, None, :3, 2]  # (M, S, 3)
        q = axis - np.asarray(params.tote_origin)
        below = q @ upv < params.tote_size[2]
        sx, sy, _ = params.tote_size
        inside = (np.abs(q @ east) <= sx / 2 - radius) & (np.abs(q @ north) <= sy / 2 - radius)
        ok &= ~np.any(below & ~inside, axis=1)
    pts = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    if not len(pts):
        return ok
    for a in range(0, m, chunk):  # blocks of poses, every point at once
        blk = P[a:a + chunk]
        local = np.einsum("mji,mpj->mpi", blk[:, :3, :3], pts[None] - blk[:, None, :3, 3])  # tool frame
        x, y, z = local[..., 0], local[..., 1], local[..., 2]
        if gripper.is_suction:
            hit = (z < -0.01) & (z > -reach) & (x * x + y * y < radius * radius)
        else:
            half = gripper.max_opening / 2
            in_finger = (np.abs(x) > half) & (np.abs(x) < half + gripper.finger_thickness + pad)
            hit = in_finger & (np.abs(y) < gripper.finger_depth / 2 + pad) & (z < -params.finger_sink) & (z > -reach)
        ok[a:a + chunk] &= ~np.any(hit, axis=1)
    return ok
