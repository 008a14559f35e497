"""Clutter mode's simplest candidates: straight down onto the top of a surface.

CNA needs a fitted plane or cylinder with enough upward normals; a small or thin surface (a pair
of scissors' handle, a whisk's wires, a glass's rim) has none.  :func:`topdown_candidates` gives
every surface, whatever its shape, candidates along ``-up`` above its centroid, at the highest
point within a cup radius: one for suction, two for fingers (closing across the surface's
narrower horizontal axis, then across the wider).  They are judged like every other candidate
(:mod:`graspkit.strategy.clutter_rank`).

References
----------
Thesis section 4.1 (the centroid baseline); ten Pas et al., "Grasp Pose Detection in Point Clouds"
(top-down candidates over a scene).
"""

from __future__ import annotations

import numpy as np

from ..grasp import Grasps
from ..grippers import GripperSpec

__all__ = ["topdown_candidates"]


def topdown_candidates(points: np.ndarray, gripper: GripperSpec, up: np.ndarray) -> Grasps:
    """Top-down grasps on one surface.

    Parameters
    ----------
    points : (K, 3) float
        The surface's points (m), K >= 3.
    gripper : GripperSpec
    up : (3,) float
        Unit direction against gravity.

    Returns
    -------
    Grasps
        One (suction) or two (fingers) grasps, scores 1 and 0.5; widths the maximum opening.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    c = pts.mean(axis=0)
    rel = pts - c
    flat = rel - np.outer(rel @ up, up)
    _, _, vt = np.linalg.svd(flat, full_matrices=False)
    major = vt[0] - (vt[0] @ up) * up
    major /= max(np.linalg.norm(major), 1e-12)
    minor = np.cross(up, major)
    lateral = np.linalg.norm(flat, axis=1)
    near = lateral <= max(gripper.cup_radius, 0.0175)
    h = pts @ up
    top = float(np.max(h[near])) if near.any() else float(np.max(h))
    pos = c + (top - c @ up) * up
    z = -up
    closings = [major] if gripper.is_suction else [minor, major]
    poses = np.tile(np.eye(4), (len(closings), 1, 1))
    for i, x in enumerate(closings):  # at most two
        poses[i, :3, 0], poses[i, :3, 1], poses[i, :3, 2], poses[i, :3, 3] = x, np.cross(z, x), z, pos
    scores = np.array([1.0, 0.5][: len(closings)])
    widths = np.full(len(closings), np.nan if gripper.is_suction else gripper.max_opening)
    return Grasps(poses, scores, widths, method="topdown", gripper=gripper.name)
