"""Clutter mode's judge: the swept tool against the rest of the frame, then the chance of success.

Every candidate block (one planner, one gripper, one surface) goes through two steps:

1. **Collisions.**  The tool, swept from the pre-grasp to the grasp with the fingers fully open
   (:func:`graspkit.collision.swept_collisions`), must clear every observed point of the frame
   (the items, the floor and the walls the camera sees, plus the caller's ``obstacles``) and the
   container's :class:`~graspkit.collision.Walls`.  The item's own surface is not an obstacle
   where the tool is meant to touch it: the closing region between the open fingers and the
   1 cm band behind a cup's lip.  A grasp that hits is dropped; ``info["dropped"]`` counts them
   by reason (``fingers``, ``cup``, ``body``, ``wall``).
2. **Chance of success.**  :func:`graspkit.robust.p_success` under ``imprecision`` writes
   ``meta["p_success"]``.  Suction sees the item's neighbourhood (the surface's cluster within
   ``max_item_radius`` of the surface, and the whole face the surface is a piece of), and its
   chance is multiplied by the share of perturbed poses whose swept cup and wrist clear the rest of
   the frame and the walls; two fingers see the whole foreground as the item and the whole frame as
   obstacles, at every perturbed pose.

References
----------
Mahler et al., "Dex-Net 2.0" (robust quality); ten Pas et al., "Grasp Pose Detection in Point
Clouds" (candidates over a whole scene, checked against the whole cloud).
"""

from __future__ import annotations

import numpy as np

from ..collision import REASON_NAMES, ObstacleIndex, SweepParams, Walls, swept_collisions
from ..grasp import Grasps
from ..grippers import GripperSpec
from ..robust import p_success, perturbations
from ..robust.fingers import perturbed_poses
from .clutter_params import ClutterParams

__all__ = ["judge_block", "REASON_NAMES"]


def judge_block(grasps: Grasps, gripper: GripperSpec, item_points: np.ndarray, index: ObstacleIndex,
                walls: Walls | None, *, up: np.ndarray, params: ClutterParams, rng: np.random.Generator,
                floor_height: float | None = None, mass: float | None = None,
                soft: bool = False) -> tuple[Grasps, dict[str, int]]:
    """Drop the colliding grasps of one block and write ``meta["p_success"]`` on the rest.

    Parameters
    ----------
    grasps : Grasps
        One block's candidates (cloud frame).
    gripper : GripperSpec
    item_points : (K, 3) float
        The points ``p_success`` takes as the item.
    index : ObstacleIndex
        The whole frame and the extra obstacles.
    walls : Walls or None
    up : (3,) float
    params : ClutterParams
        ``approach_distance``, ``imprecision``, ``samples``.
    rng : Generator
    floor_height : float, optional
        Height of the floor along ``up`` (m), for the mass estimate.
    mass : float, optional
        Item mass (kg) for suction; default estimated from ``item_points``.
    soft : bool
        Two fingers: the soft-pinch model instead of the rigid one.

    Returns
    -------
    Grasps
        The kept grasps with ``meta["p_success"]``.
    dict of str to int
        Dropped grasps per reason.
    """
    if not len(grasps):
        return grasps.with_meta(p_success=np.zeros(0)), {}
    sweep = SweepParams(approach_distance=params.approach_distance)
    hits = swept_collisions(grasps.poses, gripper, index, walls=walls, params=sweep)
    dropped = hits.counts()
    kept = grasps.filter(~hits.hit)
    if not len(kept):
        return kept.with_meta(p_success=np.zeros(0)), dropped
    res = p_success(kept.poses, item_points, gripper, obstacles=None if gripper.is_suction else index,
                    walls=None if gripper.is_suction else walls, imprecision=params.imprecision,
                    samples=params.samples, rng=rng, up=up, floor_height=floor_height, sweep=sweep, mass=mass,
                    soft=None if gripper.is_suction else soft)
    ps = res["p_success"]
    if gripper.is_suction:  # the cup's own chance ignores the neighbours: clear them at every perturbed pose too
        dp, dR = perturbations(params.imprecision, params.samples, rng)
        pert = perturbed_poses(kept.poses, dp, dR)
        clear = ~swept_collisions(pert, gripper, index, walls=walls, params=sweep).hit.reshape(len(kept), -1)
        ps = ps * clear.mean(axis=1)
    return kept.with_meta(p_success=ps), dropped
