"""Clutter mode's container: the tote's floor and walls, given or found, as background and as walls.

Clutter mode never plans on the container.  :func:`find_support` tells the item points from the
floor and the walls and gives the walls to the swept-volume test
(:class:`graspkit.collision.Walls`):

* a known :class:`graspkit.workspace.Tote` (``workspace=``): its inner box;
* otherwise the container is *found*: the dominant planes of the frame (PROSAC,
  :func:`graspkit.cloud.sac.extract_models`, on a 1 cm voxel grid).  The floor is the largest plane
  within ``support_tilt_deg`` of ``up``.  A wall is a large plane perpendicular to the floor (within the same angle) that
  rises at least ``min_wall_height`` above it.  A wall's free side is the camera's side (the camera
  sees a tote wall's inner face); the camera is the cloud's ``viewpoint`` when it has one, else
  a point 1 m above the middle of the floor.  Where no wall is seen (a near wall shows only its
  rim), the floor's footprint (its 0.1-99.9 percentile extent along the first wall and across it)
  bounds the container, up to the highest rim found.  Items are the points above the floor by
  ``floor_margin``, on the free side of every wall by ``wall_margin``, and within ``max_height`` of
  the floor;
* when no floor plane is found, the default tote of :class:`ClutterParams` (``tote_origin``...).

Either way the floor may have levels: level planes within ``floor_step`` of the floor plane that
are wider than any item both ways (``min_step_extent``) are floor too (the ARC'17 bin's embossed
floor has levels from -7 to +20 mm about its best plane, each spread over the whole bin).

References
----------
Thesis section 3.1.3 (PROSAC planes), section 6.2 (clutter).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..cloud.types import Cloud, PointsLike, as_cloud
from ..collision import Walls
from ..errors import InvalidParameterError
from ..workspace import Tote
from .._validate import as_rng, check_up
from .clutter_params import ClutterParams

__all__ = ["Support", "find_support", "tote_walls"]


@dataclass(frozen=True)
class Support:
    """What holds the items: a floor plane, walls and the item (foreground) mask.

    Attributes
    ----------
    foreground : (N,) bool
        Input rows that may be items (not floor, not wall, inside the container).
    normal : (3,) float
        Unit floor normal, pointing up.
    offset : float
        Floor plane ``normal . x + offset = 0`` (m).
    walls : Walls or None
        The floor and the walls for the swept-volume test (None with ``background="none"``).
    source : str
        ``"workspace"``, ``"planes"`` (found), ``"default tote"`` or ``"none"``.
    """

    foreground: np.ndarray
    normal: np.ndarray
    offset: float
    walls: Walls | None
    source: str

    def heights(self, points: np.ndarray) -> np.ndarray:
        """Height of ``(N, 3)`` points above the floor plane (m)."""
        return np.asarray(points, dtype=np.float64).reshape(-1, 3) @ self.normal + self.offset


def _floor_levels(p: np.ndarray, cand: np.ndarray, normal: np.ndarray, offset: float, params: ClutterParams,
                  rng: np.random.Generator) -> np.ndarray:
    """Rows of ``cand`` on the floor's raised or sunken levels: level planes at most ``floor_step``
    from the floor plane that are wider than any item both ways (``min_step_extent``).

    A real bin's floor is not one plane: the ARC'17 bin's embossed floor, seen by its SR300, has
    levels from -7 to +20 mm about its best plane, each spread over the whole bin."""
    from ..cloud.filters import voxel_grid
    from ..cloud.sac import extract_models

    out = np.zeros(len(p), dtype=bool)
    q = np.where(cand[:, None], p, 0.0)
    band = cand & (np.abs(q @ normal + offset) <= params.floor_step)
    idx = np.flatnonzero(band)
    if len(idx) < 50:
        return out
    vox = voxel_grid(p[idx], 2 * params.voxel_size, return_inverse=True)
    vp = vox.points
    level = np.zeros(len(vp), dtype=bool)
    cos_t = np.cos(np.radians(params.support_tilt_deg))
    for plane, mask in extract_models(vp, "plane", n_models=6, min_inliers=50, threshold=params.plane_threshold,
                                      rng=rng):
        pts = vp[mask]
        ext = np.sort(np.ptp(pts - pts.mean(axis=0), axis=0))[-2]
        if abs(float(np.asarray(plane.normal) @ normal)) >= cos_t and ext >= params.min_step_extent:
            level |= mask
    out[idx] = level[vox.inverse]
    return out


def tote_walls(tote: Tote, up: np.ndarray) -> Walls:
    """The inner box of ``tote`` (floor and four walls up to the rim) as :class:`Walls`."""
    east, north = tote.axes(up)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = east, north, up, tote.origin
    return Walls.box(T, tote.inner_size)


def _from_tote(p: np.ndarray, tote: Tote, up: np.ndarray, params: ClutterParams, source: str,
               rng: np.random.Generator) -> Support:
    offset = -tote.floor_height(up)
    inside = tote.inside(p, up, floor_margin=-params.floor_step, wall_margin=params.wall_margin)
    h = np.where(inside[:, None], p, 0.0) @ up + offset
    fg = inside & (h > params.floor_margin) & ~_floor_levels(p, inside, up, offset, params, rng)
    return Support(fg, up.copy(), offset, tote_walls(tote, up), source)


def _viewpoint(cloud: Cloud, floor_pts: np.ndarray, up: np.ndarray) -> np.ndarray:
    vp = np.asarray(cloud.viewpoint[:3], dtype=np.float64)
    if np.linalg.norm(vp) > 1e-9:
        return vp
    return np.median(floor_pts, axis=0) + up


def find_support(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), params: ClutterParams | None = None,
                 workspace: Tote | None = None, rng: None | int | np.random.Generator = None) -> Support:
    """The container of a tote frame: its floor, its walls and the points that may be items.

    Parameters
    ----------
    points : Cloud or (N, 3) float
        The whole frame (m); NaN rows are never items.
    up : (3,) float
        Direction against gravity.
    params : ClutterParams, optional
        ``background``: ``"auto"`` (the workspace if given, else found planes, else the default
        tote), ``"tote"`` (the workspace or the default tote), ``"planes"`` (found only) or ``"none"``.
    workspace : Tote, optional
        The known container in the cloud frame.
    rng : None, int or Generator
        Seeds the plane extraction.

    Returns
    -------
    Support
    """
    params = params or ClutterParams()
    upv = check_up(up)
    if workspace is not None and not isinstance(workspace, Tote):
        raise InvalidParameterError(f"workspace must be a graspkit.workspace.Tote, got {type(workspace).__name__}")
    cloud = as_cloud(points)
    p = cloud.points
    finite = np.isfinite(p).all(axis=1)
    mode = params.background
    if mode == "none":
        return Support(finite, upv.copy(), 0.0, None, "none")
    if workspace is not None and mode in ("auto", "tote"):
        return _from_tote(p, workspace, upv, params, "workspace", as_rng(rng))
    if mode == "tote":
        return _from_tote(p, params.tote, upv, params, "default tote", as_rng(rng))
    found = _find_planes(cloud, finite, upv, params, as_rng(rng))
    if found is not None:
        return found
    if mode == "planes":  # nothing found: everything finite may be an item
        return Support(finite, upv.copy(), 0.0, None, "none")
    return _from_tote(p, params.tote, upv, params, "default tote", as_rng(rng))


def _find_planes(cloud: Cloud, finite: np.ndarray, up: np.ndarray, params: ClutterParams,
                 rng: np.random.Generator) -> Support | None:
    from ..cloud.filters import voxel_grid
    from ..cloud.sac import extract_models

    p = cloud.points
    idx = np.flatnonzero(finite)
    if len(idx) < 50:
        return None
    vox = voxel_grid(p[idx], 2 * params.voxel_size, return_inverse=True)
    vp = vox.points
    if len(vp) < 50:
        return None
    models = extract_models(vp, "plane", n_models=params.support_planes, min_inliers=max(50, int(0.02 * len(vp))),
                            threshold=2 * params.plane_threshold, rng=rng)
    cos_t = np.cos(np.radians(params.support_tilt_deg))
    sin_t = np.sin(np.radians(params.support_tilt_deg))
    horiz, vert = [], []
    for plane, mask in models:
        n = np.asarray(plane.normal, dtype=np.float64)
        pts = vp[mask]
        ext = np.sort(np.ptp(pts - pts.mean(axis=0), axis=0))[-2]
        if ext < params.min_support_extent:  # an item's face, not the container
            continue
        c = float(n @ up)
        if abs(c) >= cos_t:
            n = n if c > 0 else -n
            horiz.append((int(mask.sum()), n, -float(np.median(pts @ n)), mask))
        elif abs(c) <= sin_t:
            vert.append((n, pts, mask))
    if not horiz:
        return None
    _, normal, offset, _ = max(horiz, key=lambda h: h[0])
    floor_vox = np.abs(vp @ normal + offset) <= 2 * params.plane_threshold
    eye = _viewpoint(cloud, vp[floor_vox], normal)
    rows, tops = [np.r_[normal, offset]], [np.inf]
    wall_vox = np.zeros(len(vp), dtype=bool)
    for n, pts, mask in vert:
        h = pts @ normal + offset
        if np.percentile(h, 95) < params.min_wall_height:
            continue
        n = n - (n @ normal) * normal
        n /= np.linalg.norm(n)
        d = -float(np.median(pts @ n))
        if eye @ n + d < 0:  # the camera sees the inner face
            n, d = -n, -d
        rows.append(np.r_[n, d])
        tops.append(float(np.percentile(h, 98)))
        wall_vox |= mask
    # the floor's footprint bounds the container where no wall plane is seen (a near wall shows its rim only)
    e1 = rows[1][:3] if len(rows) > 1 else np.linalg.svd(vp[floor_vox] - vp[floor_vox].mean(axis=0))[2][0]
    e1 = e1 - (e1 @ normal) * normal
    e1 /= np.linalg.norm(e1)
    rim = max(tops[1:], default=params.min_wall_height)
    for e in (e1, np.cross(normal, e1)):
        uv = vp[floor_vox] @ e
        lo, hi = np.percentile(uv, [0.1, 99.9])
        rows += [np.r_[e, -lo], np.r_[-e, hi]]
        tops += [rim, rim]
    planes = np.array(rows)
    q = np.where(finite[:, None], p, 0.0)
    h = q @ normal + offset
    inside = finite & (h < params.max_height)
    for row in planes[1:]:  # inside every wall, at any height (a heap above the rim is still inside)
        inside &= q @ row[:3] + row[3] > params.wall_margin
    on_wall = np.zeros(len(p), dtype=bool)
    on_wall[idx] = wall_vox[vox.inverse]
    inside &= ~on_wall
    fg = inside & (h > params.floor_margin) & ~_floor_levels(p, inside, normal, offset, params, rng)
    # Walls measure rim heights along ``up`` from the cloud origin: shift the tops by the floor offset
    walls = Walls(planes, normal.copy(), np.array([np.inf] + [t - offset for t in tops[1:]]))
    return Support(fg, normal, offset, walls, "planes")
