"""Clutter mode's simplest candidates: straight down onto the top of a surface.

CNA needs a fitted plane or cylinder with enough upward normals; a small or thin surface (a pair
of scissors' handle, a whisk's wires, a glass's rim) has none.  :func:`topdown_candidates` gives
every surface, whatever its shape, candidates along ``-up``: above its centroid at the highest
point within a cup radius, and at its highest point; for fingers at four rolls each (closing
across the surface's narrower horizontal axis first, then every 45 degrees).  They are judged like every other candidate
(:mod:`graspkit.strategy.clutter_rank`).  :func:`peak_regions` gives the item pieces too small to
be a surface (a glass's rim, a whisk's wire, the upper edge of a plate standing on edge): they
get the same top-down candidates.

References
----------
Thesis section 4.1 (the centroid baseline); ten Pas et al., "Grasp Pose Detection in Point Clouds"
(top-down candidates over a scene).
"""

from __future__ import annotations

import numpy as np

from ..cloud.filters import voxel_grid
from ..cloud.segment import euclidean_clusters
from ..grasp import Grasps
from ..grippers import GripperSpec

__all__ = ["topdown_candidates", "peak_regions"]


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
        Up to 2 (suction) or 8 (fingers) grasps; score 1 at the centroid, 0.8 at the highest point,
        0.1 less off the narrower axis; widths the maximum opening.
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
    h = pts @ up
    near = lateral <= max(gripper.cup_radius, 0.0175)
    spots = [c + ((float(np.max(h[near])) if near.any() else float(np.max(h))) - c @ up) * up]
    hi = pts[int(np.argmax(h))]  # the surface's highest point, when it is away from the centroid
    if np.linalg.norm((hi - spots[0]) - ((hi - spots[0]) @ up) * up) > 0.01:
        spots.append(hi)
    z = -up
    rolls = [0.0] if gripper.is_suction else [0.0, np.pi / 4, np.pi / 2, 3 * np.pi / 4]
    rows = []
    for k, pos in enumerate(spots):  # at most 2 spots x 4 rolls
        for r in rolls:
            x = np.cos(r) * minor + np.sin(r) * major  # roll 0: closing across the narrower axis
            T = np.eye(4)
            T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, pos
            rows.append((T, (1.0 if k == 0 else 0.8) - 0.1 * (r > 0)))
    poses = np.stack([r[0] for r in rows])
    scores = np.array([r[1] for r in rows])
    widths = np.full(len(rows), np.nan if gripper.is_suction else gripper.max_opening)
    return Grasps(poses, scores, widths, method="topdown", gripper=gripper.name)


def peak_regions(points: np.ndarray, heights: np.ndarray, *, voxel: float, tolerance: float, min_voxels: int = 3,
                 max_voxels: int = 15, max_regions: int = 8) -> list[np.ndarray]:
    """Item pieces too small to be a surface: connected voxel groups of ``min_voxels`` to
    ``max_voxels``, highest first.

    Parameters
    ----------
    points : (K, 3) float
        Item points that no surface holds (m).
    heights : (K,) float
        Their heights above the floor (m).
    voxel : float
        Voxel edge (m).
    tolerance : float
        Neighbour distance of the connected groups (m).
    min_voxels, max_voxels : int
        Size range of a piece, in voxels.
    max_regions : int
        Most pieces returned.

    Returns
    -------
    list of (k, 3) float
        Each piece's points (the input points in its voxels), highest piece first.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < min_voxels:
        return []
    vox = voxel_grid(pts, voxel, return_inverse=True)
    lab = euclidean_clusters(vox.points, tolerance, min_voxels)
    n = np.bincount(lab[lab >= 0], minlength=0) if (lab >= 0).any() else np.zeros(0, np.intp)
    keep = np.flatnonzero((n >= min_voxels) & (n <= max_voxels))
    if not len(keep):
        return []
    plab = lab[vox.inverse]
    top = np.full(len(n), -np.inf)
    np.maximum.at(top, plab[plab >= 0], np.asarray(heights, dtype=np.float64)[plab >= 0])
    order = keep[np.argsort(-top[keep], kind="stable")][:max_regions]
    return [pts[plab == k] for k in order]
