"""CNA with the Pincher on soft items: the pinch depth and spot from the robust pinch model.

The thesis pinched cloth, gloves and balloons at a fixed 1 cm below the surface (section 5.2).
With the arm's error that either stops above thin material or drives the tips into the floor.
Here :func:`graspkit.robust.soft_pinch` maps, cell by cell over the item's top, the depth with
the best chance that the tips end inside the material and above the support.  CNA's own
candidates take the depth of their cell, and the best spots of the map (the thickest parts) join
the pool as top-down pinches, so the ranking by ``p_success`` can move the pinch there.

References
----------
Thesis sections 5.2 (CNA + Pincher on deformables) and 5.3 (Baxter's 1 cm error).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..grippers import GripperSpec
from ..robust import RobustParams, soft_pinch
from ..transforms import orthonormal_axis

__all__ = ["SOFT_SPOTS", "soft_depths"]

#: Best spots of the pinch map added to CNA's pool as top-down pinches.
SOFT_SPOTS = 24


def soft_depths(points: np.ndarray, contacts: np.ndarray, approaches: np.ndarray, gripper: GripperSpec, *,
                up: np.ndarray, floor_height: float, imprecision: Any, max_depth: float,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pinch positions of CNA's candidates and the extra spots of the pinch map.

    Parameters
    ----------
    points : (N, 3) float
        The item's segment (m).
    contacts : (M, 3) float
        CNA's candidate contacts on the observed surface.
    approaches : (M, 3) float
        Their unit approaches.
    gripper : GripperSpec
        A parallel gripper.
    up : (3,) float
    floor_height : float
        Support height along ``up`` (m).
    imprecision : (float, float)
    max_depth : float
        Deepest pinch (m), below the map's choice when that is deeper.
    rng : Generator

    Returns
    -------
    positions : (M, 3) float
        Each candidate's contact pushed along its approach to the depth of its cell (never below
        ``floor_clearance`` above the support).
    spot_positions : (S, 3) float
        The map's best spots (``S <= SOFT_SPOTS``), tool centre points of top-down pinches.
    spot_tops : (S, 3) float
        The material's top above each spot (the observed contact).
    """
    sp = soft_pinch(points, gripper, up=up, floor_height=floor_height, imprecision=imprecision, rng=rng)
    e1 = orthonormal_axis(up)
    e2 = np.cross(up, e1)

    def uv(x: np.ndarray) -> np.ndarray:
        return np.stack([x @ e1, x @ e2], axis=-1)

    if not len(sp.positions):
        return contacts.copy(), np.zeros((0, 3)), np.zeros((0, 3))
    _, idx = cKDTree(uv(sp.positions)).query(uv(contacts))
    best = np.minimum(sp.depth, max_depth)
    depth = best[idx]
    descent = np.maximum(-(approaches @ up), 1e-3)
    room = np.maximum((contacts @ up - floor_height - RobustParams().floor_clearance) / descent, 0.0)
    positions = contacts + np.minimum(depth / descent, room)[:, None] * approaches
    k = min(SOFT_SPOTS, len(sp.positions))
    tops = sp.positions[:k] + sp.depth[:k, None] * up
    spots = tops - best[:k, None] * up
    return positions, spots, tops
