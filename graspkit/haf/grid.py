"""Height grids of a cloud seen along the approach direction, for all gripper rolls at once.

The cloud is expressed in a frame whose z axis is ``-approach`` (the "height" axis).  For each
roll ``theta`` the frame is turned about that axis and the points are binned into square cells;
a cell keeps the highest point (thesis Fig. 3.1).  Rows of a rolled grid run along the closing
direction of the fingers for that roll, columns along the jaws.  All rolls are built by one
scatter-max over ``(R, N)`` cell indices, and their integral images (thesis Eqs. 3.4-3.5) by two
cumulative sums over the batch: no loop per roll, cell or window.

References
----------
Thesis section 3.1.1, Figures 3.1 and 3.3, Eqs. 3.4-3.5; haf_grasping (D. Fischinger).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cloud.types import PointsLike, as_points
from ..errors import EmptyCloudError, InvalidParameterError
from ..transforms import frame_from_approach
from .params import HAFGridParams, roll_angles

__all__ = ["HeightGrids", "height_grids", "integral_images", "base_frame"]


def base_frame(approach: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation with columns ``x0, y0, approach``; roll 0 closes along ``x0``.

    ``x0`` is the cloud's x axis made perpendicular to the approach (its y axis when the
    approach is along x), so roll 0 of a top-down grasp closes along the cloud x axis.
    """
    a = np.asarray(approach, dtype=np.float64)
    a = a / np.linalg.norm(a)
    hint = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return frame_from_approach(a, hint)


def integral_images(heights: np.ndarray) -> np.ndarray:
    """Integral images of a batch of grids (thesis Eq. 3.4).

    Parameters
    ----------
    heights : (..., H, W) float
        Height grids.

    Returns
    -------
    (..., H + 1, W + 1) float64
        ``AH[..., a, b] = sum(heights[..., :a, :b])``; the sum over rows ``r0:r1`` and columns
        ``c0:c1`` is ``AH[r1, c1] - AH[r0, c1] - AH[r1, c0] + AH[r0, c0]`` (4 look-ups).
    """
    h = np.asarray(heights, dtype=np.float64)
    out = np.zeros(h.shape[:-2] + (h.shape[-2] + 1, h.shape[-1] + 1))
    out[..., 1:, 1:] = h.cumsum(axis=-2).cumsum(axis=-1)
    return out


@dataclass
class HeightGrids:
    """Height grids for ``R`` rolls and the geometry to map cells back to the cloud frame.

    Attributes
    ----------
    heights : (R, H, W) float64
        Highest point of each cell above the support plane (m), >= 0; 0 where there is no data.
    observed : (R, H, W) bool
        Cells that received at least one point.
    integral : (R, H + 1, W + 1) float64
        Integral images of ``heights``.
    rolls : (R,) float
        Roll angles (rad) about the approach; roll ``theta`` closes along
        ``cos(theta) x0 + sin(theta) y0``.
    frame : (3, 3) float
        Columns ``x0, y0, approach`` in the cloud frame.
    center : (3,) float
        Grid centre on the support plane, cloud frame (m).
    base : float
        Height of the support plane along ``-approach`` in the cloud frame (m).
    cell_size : float
        Cell edge (m).
    """

    heights: np.ndarray
    observed: np.ndarray
    integral: np.ndarray
    rolls: np.ndarray
    frame: np.ndarray
    center: np.ndarray
    base: float
    cell_size: float

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(R, H, W)``."""
        return tuple(self.heights.shape)  # type: ignore[return-value]

    @property
    def approach(self) -> np.ndarray:
        """(3,) approach direction (gripper into the scene)."""
        return self.frame[:, 2]

    def axes(self, roll_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closing (row) and jaw (column) axes ``(M, 3)`` of the given rolls, cloud frame."""
        th = self.rolls[np.asarray(roll_index, dtype=np.intp)]
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        x0, y0 = self.frame[:, 0], self.frame[:, 1]
        return c * x0 + s * y0, -s * x0 + c * y0

    def cell_offsets(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre offsets (m) from the grid centre along the rolled closing and jaw axes."""
        _, h, w = self.shape
        u = (np.asarray(rows, dtype=np.float64) + 0.5 - h / 2) * self.cell_size
        v = (np.asarray(cols, dtype=np.float64) + 0.5 - w / 2) * self.cell_size
        return u, v

    def cell_points(self, roll_index: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                    height: np.ndarray) -> np.ndarray:
        """``(M, 3)`` cloud-frame points at cell centres and the given heights above the base."""
        xr, yr = self.axes(roll_index)
        u, v = self.cell_offsets(rows, cols)
        up = -self.approach
        h = self.base + np.asarray(height, dtype=np.float64)
        return self.center + u[:, None] * xr + v[:, None] * yr + h[:, None] * up

    def rotations(self, roll_index: np.ndarray) -> np.ndarray:
        """``(M, 3, 3)`` tool rotations: x = closing, y = jaw, z = approach."""
        xr, yr = self.axes(roll_index)
        z = np.broadcast_to(self.approach, xr.shape)
        return np.stack([xr, yr, z], axis=-1)

    def base_coordinates(self, roll_index: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """``(M, 2)`` cell-centre coordinates (m) along ``x0, y0`` relative to the centre."""
        th = self.rolls[np.asarray(roll_index, dtype=np.intp)]
        u, v = self.cell_offsets(rows, cols)
        c, s = np.cos(th), np.sin(th)
        return np.stack([u * c - v * s, u * s + v * c], axis=-1)


def height_grids(
    points: PointsLike,
    params: HAFGridParams | None = None,
    *,
    up: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> HeightGrids:
    """Height grids of ``points`` for every roll of ``params`` (thesis Fig. 3.1).

    Parameters
    ----------
    points : (N, 3) float or Cloud
        The scene or object segment, metres.
    params : HAFGridParams, optional
        Grid size, cell size, rolls, approach, search centre and support plane.
    up : (3,) float
        Direction against gravity; the default approach is ``-up``.

    Returns
    -------
    HeightGrids
        ``(R, H, W)`` height grids, integral images and the cell-to-cloud geometry.

    Raises
    ------
    EmptyCloudError
        When no point falls inside the grid.
    """
    p = params or HAFGridParams()
    pts = as_points(points, name="points")
    from .._validate import check_up

    upv = check_up(up)
    approach = -upv if p.approach is None else np.asarray(p.approach, dtype=np.float64)
    approach = approach / np.linalg.norm(approach)
    frame = base_frame(approach)
    hdir = -approach
    center = pts.mean(axis=0) if p.search_center is None else np.asarray(p.search_center, dtype=np.float64)
    center = center - (center @ hdir) * hdir  # onto the plane through the origin
    nr, nc = p.grid_shape
    cell = p.cell_size

    rel = pts - center
    s = rel @ frame[:, 0]
    t = rel @ frame[:, 1]
    hraw = pts @ hdir
    radius = 0.5 * cell * np.hypot(nr, nc) + cell
    keep = s * s + t * t <= radius * radius
    if not keep.any():
        raise EmptyCloudError(
            f"no point lies within {radius:.3f} m of the search centre {np.round(center, 3).tolist()} "
            "across the approach; move search_center or enlarge grid_shape"
        )
    s, t, hraw = s[keep], t[keep], hraw[keep]
    base = float(min(0.0, hraw.min())) if p.base_height is None else float(p.base_height)
    h = np.maximum(hraw - base, 0.0)

    rolls = roll_angles(p)
    R = len(rolls)
    n_cells = R * nr * nc
    c, sn = np.cos(rolls), np.sin(rolls)
    off = int(np.ceil(radius / cell)) + max(nr, nc)  # keeps cell coordinates positive: trunc == floor
    su, tu = s / cell, t / cell
    # (R, N) cell indices of every point in every roll, in place (a few passes over R x N)
    u = np.multiply.outer(c, su)
    u += np.multiply.outer(sn, tu)
    u += nr / 2 + off
    i = u.astype(np.intp)
    i -= off
    np.multiply.outer(-sn, su, out=u)
    u += np.multiply.outer(c, tu)
    u += nc / 2 + off
    j = u.astype(np.intp)
    j -= off
    outside = (i.view(np.uintp) >= nr) | (j.view(np.uintp) >= nc)  # negative -> huge unsigned
    flat = i
    flat *= nc
    flat += j
    flat += (np.arange(R, dtype=np.intp) * (nr * nc))[:, None]
    flat[outside] = n_cells  # one trash cell instead of compacting the arrays
    heights = np.zeros(n_cells + 1)
    np.maximum.at(heights, flat.ravel(), np.tile(h, R))  # contiguous 1-D operands: the fast path
    observed = np.bincount(flat.ravel(), minlength=n_cells + 1)[:n_cells] > 0
    heights = heights[:n_cells].reshape(R, nr, nc)
    if not np.isfinite(heights).all():  # pragma: no cover - as_points rejects inf
        raise InvalidParameterError("non-finite heights in the grid")
    return HeightGrids(
        heights=heights,
        observed=observed.reshape(heights.shape),
        integral=integral_images(heights),
        rolls=rolls,
        frame=frame,
        center=center,
        base=base,
        cell_size=cell,
    )
