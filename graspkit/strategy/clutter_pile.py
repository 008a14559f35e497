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

__all__ = ["PileMap", "height_above"]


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

    def above(self, queries: np.ndarray) -> np.ndarray:
        """``max(0, highest item point near each query - its height)`` (M,) in m; 0 where none is near."""
        q = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
        if self.near is None or not len(q):
            return np.zeros(len(q))
        qij = np.floor((q @ self.axes.T - self.lo) / self.cell).astype(np.intp)
        ok = (qij >= 0).all(axis=1) & (qij[:, 0] < self.near.shape[0]) & (qij[:, 1] < self.near.shape[1])
        top = np.full(len(q), -np.inf)
        top[ok] = self.near[qij[ok, 0], qij[ok, 1]]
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
