"""The space a camera above the scene did not see, as a height map the swept tool must stay above.

Observed points say only where something is.  A camera above a tote also leaves space it did not
see: below every surface it saw, the holes it leaves on steep walls, and everything beyond its view
(the upper part of a tote's walls).  :class:`UnseenSpace` maps that space in columns along ``up``;
:func:`graspkit.collision.swept_collisions` (``unseen=``) keeps the swept tool above it, and
:func:`graspkit.robust.rank_robust` builds it whenever the obstacles are a whole frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validate import check_positive, check_up
from .errors import InvalidParameterError
from .transforms import orthonormal_axis

__all__ = ["UnseenSpace", "FRAME_COVERAGE", "FRAME_REACH", "WALLED_RISE", "MAP_POINTS", "dot3"]


def dot3(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``p @ v`` for (..., 3) points and a 3-vector, without BLAS (for a 3-long inner product its call costs
    more than the work)."""
    return p[..., 0] * v[0] + p[..., 1] * v[1] + p[..., 2] * v[2]


def _points(value: Any, name: str) -> np.ndarray:
    """``value`` as an (N, 3) float array (an empty input as (0, 3)), or a named error."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be an (N, 3) array of points (m), got {type(value).__name__}") from None
    if arr.size == 0:
        return arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidParameterError(f"{name} must be an (N, 3) array of points (m), got shape {arr.shape}")
    return arr


def _spread_subset(pts: np.ndarray, n: int) -> np.ndarray:
    """At most ``n`` rows of ``pts``, spread over the whole array without aliasing on its order.

    Row ``i * P mod N`` for ``i < n``, with ``P`` a prime larger than any cloud: distinct rows (``P``
    and ``N`` are coprime) that a regular order of the input (an organized frame, a grid) cannot
    line up with, as a stride can.  Deterministic.
    """
    if len(pts) <= n:
        return pts
    return pts[(np.arange(n, dtype=np.int64) * 2_654_435_761) % len(pts)]


#: Least :attr:`UnseenSpace.coverage` of obstacles that are a whole frame.
FRAME_COVERAGE = 0.5
#: How far around the item's footprint the frame must be known (m).
FRAME_REACH = 0.10
#: Most obstacle (and item) points the map is built from: a spread subset of a larger frame.
MAP_POINTS = 50_000
#: A frame whose edge stands this much above the item's support is walled in (m).
WALLED_RISE = 0.05


class UnseenSpace:
    """The space a camera above the scene did not see, as a height map along ``up``.

    Each column (a ``cell`` square seen along ``up``) is blocked up to the highest point observed in
    it: a camera that sees a surface does not see what lies below it, and a tool passing under an
    observed surface must have come through it.  The item's own columns are blocked up to its
    support only (the item is tested point by point).  A column the frame left empty takes the
    highest of its neighbours within ``fill`` cells (a depth camera's holes on steep walls and at
    edges); a column still empty is unknown and blocked up to the highest obstacle point.
    The columns beyond the frame are blocked as ``beyond`` says.  The map is then dilated by
    ``dilate`` cells, which gives the tool that much margin for the arm's error across the columns.

    The model holds for a whole frame, which :attr:`coverage` tells: the share of the columns around
    the item (its footprint grown by :data:`FRAME_REACH` on every side; without an item, the frame's
    bounding rectangle) that hold a point once the holes are filled.  A few obstacle points that are
    not a frame (a neighbour, a wall) leave most of them empty, and
    :func:`graspkit.robust.rank_robust` then tests the points alone (below :data:`FRAME_COVERAGE`).

    Parameters
    ----------
    obstacles : (P, 3) float or ObstacleIndex
        The rest of the frame.
    up : (3,) float
        Unit vector.
    item : (N, 3) float, optional
        The item's segment.
    support : float, optional
        Height of the item's support along ``up`` (default the segment's lowest points).
    cell : float
        Column side (m).
    fill, dilate : int
        Hole filling and dilation radii (cells).
    beyond : float, optional
        Blocked height of the columns beyond the frame.  Default: a frame walled in (along its
        border, the median of the highest known height among the outermost three columns, more than
        :data:`WALLED_RISE` above the item's support: a tote) has walls that go on out of view, so
        everything beyond it is blocked (``inf``); any other frame (a table) goes on as its edge
        does, blocked up to the edge's highest point.
    """

    __slots__ = ("up", "e1", "e2", "cell", "lo", "shape", "height", "unknown", "beyond", "coverage")

    #: Share of known columns around the item (see above).
    coverage: float

    def __init__(self, obstacles: Any, up: Any, *, item: Any = None, support: float | None = None,
                 cell: float = 0.01, fill: int = 2, dilate: int = 1, beyond: float | None = None) -> None:
        from scipy.ndimage import maximum_filter

        u = check_up(up)
        cell = check_positive("cell", cell, "m")
        for name, v in (("fill", fill), ("dilate", dilate)):
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 0:
                raise InvalidParameterError(f"{name} must be a whole number of cells >= 0, got {v!r}")
        pts = _points(getattr(obstacles, "points", obstacles), "obstacles")
        pts = _spread_subset(pts, MAP_POINTS)  # some tens of points per column are plenty
        pts = pts[np.isfinite(pts).all(axis=1)]
        seg = np.zeros((0, 3))
        if item is not None:
            seg = _spread_subset(_points(item, "item"), MAP_POINTS)
            seg = seg[np.isfinite(seg).all(axis=1)]
        self.up, self.cell = u, float(cell)
        self.e1 = orthonormal_axis(self.up)
        self.e2 = np.cross(self.up, self.e1)
        self.beyond = np.inf if beyond is None else float(beyond)
        both = np.concatenate([pts, seg])
        if not len(both):
            self.lo, self.shape = np.zeros(2), (1, 1)
            self.height = np.full((1, 1), -np.inf)
            self.unknown = -np.inf
            self.coverage = 0.0
            return
        uv = np.stack([dot3(both, self.e1), dot3(both, self.e2)], axis=-1)
        self.lo = uv.min(axis=0)
        ij = np.floor((uv - self.lo) / self.cell).astype(np.intp)
        self.shape = tuple(int(v) for v in ij.max(axis=0) + 1)
        flat = ij[:, 0] * self.shape[1] + ij[:, 1]
        h = dot3(both, self.up)
        top = np.full(self.shape[0] * self.shape[1], -np.inf)
        np.maximum.at(top, flat[:len(pts)], h[:len(pts)])
        # the item's support, or without an item the frame's low points
        base = float(support) if support is not None else float(np.percentile(h[len(pts):] if len(seg) else h,
                                                                               1.0 if len(seg) else 5.0))
        if len(seg):
            item_cells = np.unique(flat[len(pts):])
            top[item_cells] = np.where(np.isfinite(top[item_cells]), np.minimum(top[item_cells], base), base)
        top = top.reshape(self.shape)
        self.unknown = float(h[:len(pts)].max()) if len(pts) else float(h.max())
        seen = np.isfinite(top)
        if fill > 0:
            near = maximum_filter(np.where(seen, top, -np.inf), size=2 * int(fill) + 1, mode="constant", cval=-np.inf)
            top = np.where(seen, top, near)
        self.coverage = self._coverage(np.isfinite(top), ij[len(pts):] if len(seg) else None)
        if beyond is None:  # a frame walled in (a tote): its walls go on out of view; else its floor does
            k = 3  # the edge: at each place along the border, the highest known of the outermost k columns
            edge = np.concatenate([top[:k].max(axis=0), top[-k:].max(axis=0), top[:, :k].max(axis=1),
                                   top[:, -k:].max(axis=1)])
            edge = edge[np.isfinite(edge)]
            walled = not len(edge) or float(np.median(edge)) > base + WALLED_RISE
            self.beyond = np.inf if walled else float(edge.max())
        top = np.where(np.isfinite(top), top, self.unknown)
        if dilate > 0:
            top = maximum_filter(top, size=2 * int(dilate) + 1, mode="constant", cval=self.unknown)
        self.height = top

    def _coverage(self, known: np.ndarray, item_ij: np.ndarray | None) -> float:
        """Share of known columns: around the item (its footprint grown by ``FRAME_REACH``), or the frame's."""
        if item_ij is None or not len(item_ij):
            return float(known.mean())
        r = int(np.ceil(FRAME_REACH / self.cell))
        lo, hi = item_ij.min(axis=0) - r, item_ij.max(axis=0) + r + 1
        total = int(np.prod(hi - lo))
        a, b = np.maximum(lo, 0), np.minimum(hi, self.shape)
        return float(known[a[0]:b[0], a[1]:b[1]].sum()) / total

    def blocked_height(self, points: np.ndarray) -> np.ndarray:
        """Height along ``up`` up to which the column of each point is blocked (``(...,)``)."""
        q = np.asarray(points, dtype=np.float64)
        ij0 = np.floor((dot3(q, self.e1) - self.lo[0]) / self.cell).astype(np.intp)
        ij1 = np.floor((dot3(q, self.e2) - self.lo[1]) / self.cell).astype(np.intp)
        inside = (ij0 >= 0) & (ij0 < self.shape[0]) & (ij1 >= 0) & (ij1 < self.shape[1])
        v = self.height[np.clip(ij0, 0, self.shape[0] - 1), np.clip(ij1, 0, self.shape[1] - 1)]
        return np.where(inside, v, self.beyond)
