"""Soft items: the pinch depth and spot that get the fingertips into the material and off the support.

References
----------
Thesis section 5.2 (CNA with the Pincher on cloth and gloves) and 5.3 (the arm stops short).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..cloud.types import PointsLike, as_points
from ..collision import half_openings
from ..errors import InvalidParameterError
from ..grippers import GripperSpec, get_gripper
from .fingers import perturbed_poses
from .params import RobustParams, TopMap, check_up, perturbations, support_level

__all__ = ["SoftPinch", "soft_pinch", "soft_pinch_success"]

@dataclass(frozen=True)
class SoftPinch:
    """Pinch spots on a soft item, best first.

    Attributes
    ----------
    positions : (S, 3) float
        Tool centre point (midpoint of the fingertips) of each pinch, approach ``-up`` (m).
    depth : (S,) float
        How far below the material's top the tips are sent (m).
    p_success : (S,) float
        Chance the tips end inside the material and above the support, under the imprecision.
    thickness : (S,) float
        Material's top above the support at the spot (m).
    floor : float
        Support height along ``up`` (m).
    """

    positions: np.ndarray
    depth: np.ndarray
    p_success: np.ndarray
    thickness: np.ndarray
    floor: float


def _tip_offset(g: GripperSpec, half_w: np.ndarray | float) -> np.ndarray | float:
    return half_w + g.finger_thickness / 2


def _soft_hits(tops: np.ndarray, h_tips: np.ndarray, floor: float, p: RobustParams) -> np.ndarray:
    """Tips (..., 2) inside the material (below its top + reach) and above the support."""
    return (h_tips.max(axis=-1) <= tops + p.soft_reach) & (h_tips.min(axis=-1) >= floor + p.floor_clearance)


def soft_pinch_success(poses: np.ndarray, points: PointsLike, gripper: GripperSpec, *, dp: np.ndarray,
                       dR: np.ndarray, up: Any = (0.0, 0.0, 1.0), widths: Any = None, floor_height: float | None = None,
                       params: RobustParams | None = None) -> np.ndarray:
    """Per-pose success ``(M, K)`` of pinches of a soft item: the tips end in the material, above the support.

    Parameters
    ----------
    poses : (M, 4, 4) float
    points : (N, 3) float
        The item's segment.
    gripper : GripperSpec
        A parallel gripper.
    dp, dR : (K, 3), (K, 3, 3) float
        The perturbations (:func:`perturbations`).
    up : (3,) float
    widths : (M,) float, optional
        Openings (default the maximum).
    floor_height : float, optional
        Support height along ``up``; default the segment's lowest points (1st percentile).
    params : RobustParams, optional
    """
    p = params or RobustParams()
    u = check_up(up)
    pts = as_points(points, name="points", min_points=1)
    P, half_w = half_openings(poses, gripper, widths)
    floor = support_level(pts, u, floor_height)
    top = TopMap(pts, u, max(p.voxel, 0.005))
    M, K = len(P), len(dp)
    pert = perturbed_poses(P, dp, dR)
    xt = np.repeat(_tip_offset(gripper, half_w), K)
    tips = pert[:, None, :3, 3] + np.stack([xt, -xt], axis=1)[..., None] * pert[:, None, :3, 0]  # (MK, 2, 3)
    tops = top.lookup(top.uv(pert[:, :3, 3]))
    ok = _soft_hits(np.where(np.isfinite(tops), tops, -np.inf), tips @ u, floor, p)
    return ok.reshape(M, K).astype(np.float64)


def soft_pinch(points: PointsLike, gripper: str | GripperSpec = "pincher", *, up: Any = (0.0, 0.0, 1.0),
               floor_height: float | None = None, imprecision: Any = (0.01, 2.0), samples: int = 16,
               rng: None | int | np.random.Generator = None, params: RobustParams | None = None,
               max_spots: int = 400, depths: int = 21) -> SoftPinch:
    """Where and how deep to pinch a soft item so that the tips reach it without touching the support.

    Every cell of the item's top map (a grid perpendicular to ``up``) is a candidate spot, at
    ``depths`` depths from 0 to its thickness.  Under the same perturbations as :func:`p_success`
    the tips must end below the material's top there (within ``soft_reach``) and at least
    ``floor_clearance`` above the support.  Each spot takes the depth of highest chance (the middle
    one among equals, for margin both ways); spots rank by that chance, then by thickness.

    Parameters
    ----------
    points : (N, 3) float
        The soft item's segment, metres.
    gripper : str or GripperSpec
        A parallel gripper, fully open.
    up : (3,) float
    floor_height : float, optional
        Support height along ``up``; default the segment's lowest points (1st percentile).
    imprecision, samples, rng
        As for :func:`p_success`.
    params : RobustParams, optional
    max_spots : int
        Cap on the candidate spots (an even subset of the cells beyond it).
    depths : int
        Depths tried per spot.

    Returns
    -------
    SoftPinch
    """
    p = params or RobustParams()
    g = get_gripper(gripper)
    if g.is_suction:
        raise InvalidParameterError(f"soft_pinch needs a parallel gripper, got {g.name!r} (suction)")
    u = check_up(up)
    pts = as_points(points, name="points", min_points=1)
    floor = support_level(pts, u, floor_height)
    dp, dR = perturbations(imprecision, samples, rng)
    top = TopMap(pts, u, max(p.voxel, 0.005))
    ci, cj = np.nonzero(np.isfinite(top.top))
    if len(ci) > max_spots:
        keep = np.linspace(0, len(ci) - 1, int(max_spots)).astype(np.intp)
        ci, cj = ci[keep], cj[keep]
    uv = top.lo + (np.stack([ci, cj], axis=-1) + 0.5) * top.cell  # (S, 2)
    h_top = top.top[ci, cj]
    thick = h_top - floor
    frac = np.linspace(0.0, 1.0, int(depths))
    d = np.clip(thick, 0.0, None)[:, None] * frac[None]  # (S, D)
    # tips of a top-down pinch (z = -up, x = e1) under each perturbation
    R0 = np.stack([top.e1, np.cross(-u, top.e1), -u], axis=1)
    xt = _tip_offset(g, g.max_opening / 2)
    tip_dh = xt * np.einsum("i,ij,kj->k", u, R0, dR[:, :, 0])  # height change of the +x tip (K,)
    dz = dp @ u
    duv = np.stack([dp @ top.e1, dp @ top.e2], axis=-1)  # (K, 2)
    tops = top.lookup(uv[:, None] + duv[None])  # (S, K)
    tops = np.where(np.isfinite(tops), tops, -np.inf)
    h_c = h_top[:, None, None] - d[:, :, None] + dz[None, None]  # (S, D, K) centre height
    h_tips = np.stack([h_c + tip_dh, h_c - tip_dh], axis=-1)
    ok = _soft_hits(tops[:, None, :], h_tips, floor, p)
    pd = ok.mean(axis=2)  # (S, D)
    best = pd.max(axis=1)
    ties = np.isclose(pd, best[:, None])
    rank = np.cumsum(ties, axis=1)
    pick = np.argmax(rank >= (ties.sum(axis=1)[:, None] + 1) // 2, axis=1)
    depth = d[np.arange(len(d)), pick]
    order = np.lexsort((-thick, -best))
    pos = uv[:, 0, None] * top.e1 + uv[:, 1, None] * top.e2 + (h_top - depth)[:, None] * u
    return SoftPinch(pos[order], depth[order], best[order], thick[order], floor)


