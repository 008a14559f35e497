"""Clutter mode's pile order: how far the items beside a grasp rise above it.

An item under another cannot be lifted without dragging the one on top (a double pick, or the top
item left hanging), and a grasp beside a taller neighbour is the first to touch it under the arm's
error.  The top of the pile goes first.  :func:`height_above` measures, for each grasp, how much
higher the highest item point within ``radius`` of it (across ``up``) rises: 0 on the top of the
pile, several centimetres on an item under or beside a taller one.  Clutter mode subtracts a
penalty that grows with it (:class:`~graspkit.strategy.clutter_params.ClutterParams`
``cover_weight``), so the covered item waits until what is on it is gone.

References
----------
Thesis section 6.2 (picking from clutter); ten Pas et al., "Grasp Pose Detection in Point Clouds"
(IJRR 2017, the top of the pile first in the clutter-removal runs).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter

__all__ = ["PileMap", "height_above", "merge_faces"]


class PileMap:
    """The frame's item heights on a grid across ``up``, each cell the highest within ``radius``.

    Built once per frame; :meth:`above` then answers for any number of grasps.

    Parameters
    ----------
    items : (N, 3) float
        The item (foreground) points of the frame (m).
    normal : (3,) float
        Unit floor normal (up).
    offset : float
        Floor plane ``normal . x + offset = 0`` (m).
    radius : float
        Horizontal radius (m) around a query whose cells count.
    cell : float
        Edge of the grid's cells (m).
    """

    def __init__(self, items: np.ndarray, normal: np.ndarray, offset: float, *, radius: float = 0.03,
                 cell: float = 0.01) -> None:
        pts = np.asarray(items, dtype=np.float64).reshape(-1, 3)
        n = np.asarray(normal, dtype=np.float64)
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        self.axes = np.stack([e1, np.cross(n, e1)])
        self.normal, self.offset, self.cell = n, float(offset), float(cell)
        self.near = None
        if not len(pts):
            return
        uv = pts @ self.axes.T
        self.lo = uv.min(axis=0) - radius - cell
        ij = np.floor((uv - self.lo) / cell).astype(np.intp)
        k = int(np.ceil(radius / cell))
        shape = tuple(ij.max(axis=0) + k + 2)
        hmap = np.full(shape, -np.inf)
        np.maximum.at(hmap, (ij[:, 0], ij[:, 1]), pts @ n + offset)
        di, dj = np.mgrid[-k:k + 1, -k:k + 1]
        disk = (di * di + dj * dj) * cell * cell <= (radius + 0.5 * cell) ** 2
        self.near = maximum_filter(hmap, footprint=disk, mode="constant", cval=-np.inf)

    def top(self, queries: np.ndarray) -> np.ndarray:
        """Height above the floor (m) of the highest point within ``radius`` of each query, (M,); -inf where none."""
        q = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
        out = np.full(len(q), -np.inf)
        if self.near is None or not len(q):
            return out
        qij = np.floor((q @ self.axes.T - self.lo) / self.cell).astype(np.intp)
        ok = (qij >= 0).all(axis=1) & (qij[:, 0] < self.near.shape[0]) & (qij[:, 1] < self.near.shape[1])
        out[ok] = self.near[qij[ok, 0], qij[ok, 1]]
        return out

    def above(self, queries: np.ndarray) -> np.ndarray:
        """``max(0, highest item point near each query - its height)`` (M,) in m; 0 where none is near."""
        q = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
        top = self.top(q)
        return np.where(np.isfinite(top), np.maximum(top - (q @ self.normal + self.offset), 0.0), 0.0)


def height_above(items: np.ndarray, queries: np.ndarray, normal: np.ndarray, offset: float, *,
                 radius: float = 0.03, cell: float = 0.01) -> np.ndarray:
    """How far the item points within ``radius`` of each query rise above it (m, >= 0).

    Parameters
    ----------
    items : (N, 3) float
        The item (foreground) points of the frame (m).
    queries : (M, 3) float
        Grasp positions (m).
    normal : (3,) float
        Unit floor normal (up).
    offset : float
        Floor plane ``normal . x + offset = 0`` (m).
    radius : float
        Horizontal radius (m) around each query.
    cell : float
        Edge of the height map's cells (m).

    Returns
    -------
    (M,) float
        See :meth:`PileMap.above`.
    """
    return PileMap(items, normal, offset, radius=radius, cell=cell).above(queries)


def merge_faces(faces: list[np.ndarray], frame: "PileMap", *, max_angle_deg: float = 5.0, max_offset: float = 0.004,
                max_extent: float = 0.35, step: float = 0.01, dip: float = 0.004) -> np.ndarray:
    """One id per face for the plane pieces that are one item's face, cut apart by what lies on it.

    Two plane pieces are one face when they are coplanar (normals within ``max_angle_deg``, each
    centroid within ``max_offset`` of the other's plane), span at most ``max_extent`` together, and
    the frame never dips below their plane between their centroids (no floor or gap shows between
    them: what separates them lies on top, or is in a shadow).

    Parameters
    ----------
    faces : list of (K_i, 3) float
        The points of each plane piece (m).
    frame : PileMap
        The whole frame's heights with ``radius`` 0 (floor included).

    Returns
    -------
    (F,) int
        Face id per piece (the smallest index of the face's pieces).
    """
    F = len(faces)
    ids = np.arange(F)
    if F < 2:
        return ids
    n = np.asarray(frame.normal)
    cen = np.stack([f.mean(axis=0) for f in faces])
    nrm = np.stack([np.linalg.svd(f - f.mean(axis=0), full_matrices=False)[2][-1] for f in faces])
    nrm *= np.where(nrm @ n < 0, -1.0, 1.0)[:, None]
    lo = np.stack([f.min(axis=0) for f in faces])
    hi = np.stack([f.max(axis=0) for f in faces])
    i, j = np.triu_indices(F, 1)
    d = cen[j] - cen[i]
    coplanar = ((np.einsum("pd,pd->p", nrm[i], nrm[j]) >= np.cos(np.radians(max_angle_deg)))
                & (np.abs(np.einsum("pd,pd->p", d, nrm[i])) <= max_offset)
                & (np.abs(np.einsum("pd,pd->p", d, nrm[j])) <= max_offset)
                & (np.max(np.maximum(hi[i], hi[j]) - np.minimum(lo[i], lo[j]), axis=1) <= max_extent))
    i, j = i[coplanar], j[coplanar]
    if not len(i):
        return ids
    k = int(np.ceil(float(np.linalg.norm(cen[j] - cen[i], axis=1).max()) / step)) + 1
    t = np.linspace(0.0, 1.0, k)
    line = cen[i][:, None] + t[None, :, None] * (cen[j] - cen[i])[:, None]  # (P, k, 3)
    h = frame.top(line.reshape(-1, 3)).reshape(len(i), k)
    plane_h = line.reshape(-1, 3) @ n + frame.offset
    gap = np.isfinite(h) & (h < plane_h.reshape(len(i), k) - dip)
    for a, b in zip(i[~gap.any(axis=1)], j[~gap.any(axis=1)]):  # union of the pairs (at most F^2 / 2)
        ra, rb = ids[a], ids[b]
        while ids[ra] != ra:
            ra = ids[ra]
        while ids[rb] != rb:
            rb = ids[rb]
        ids[max(ra, rb)] = min(ra, rb)
    for f in range(F):
        r = f
        while ids[r] != r:
            r = ids[r]
        ids[f] = r
    return ids
