"""A box on a table as depth cameras around and above it see it (the AGILE and HAF wide tests)."""

from __future__ import annotations

import numpy as np

#: The box: 10 cm long (its x), 6 cm wide (its y), 6 cm tall, lying on the table z = 0.
BOX_SIZE = (0.10, 0.06, 0.06)


def box_on_table(yaw: float = 0.3, *, size: tuple[float, float, float] = BOX_SIZE, spacing: float = 0.003,
                 margin: float = 0.08, noise: float = 0.0005, rng: int = 0) -> np.ndarray:
    """(N, 3) points (m, z up) of the visible faces of a box on a table: its top, its four sides and the table.

    The box is centred on the origin, turned by ``yaw`` about z; the table (z = 0) reaches
    ``margin`` beyond it; the bottom face, on the table, is not seen.  Points are uniform at about
    one per ``spacing``^2, with Gaussian noise of ``noise`` (m).
    """
    g = np.random.default_rng(rng)
    ext = np.asarray(size, float)

    def face(axis: int, value: float) -> np.ndarray:
        others = [a for a in range(3) if a != axis]
        n = int(np.prod(ext[others]) / spacing ** 2)
        p = g.uniform(-0.5, 0.5, (n, 3)) * ext
        p[:, axis] = value
        return p

    faces = [face(2, ext[2] / 2)] + [face(a, s * ext[a] / 2) for a in (0, 1) for s in (-1.0, 1.0)]
    box = np.concatenate(faces) + [0.0, 0.0, ext[2] / 2]
    span = ext[:2] + 2 * margin
    t = g.uniform(-0.5, 0.5, (int(np.prod(span) / spacing ** 2), 2)) * span
    t = t[(np.abs(t[:, 0]) > ext[0] / 2) | (np.abs(t[:, 1]) > ext[1] / 2)]
    pts = np.concatenate([box, np.c_[t, np.zeros(len(t))]])
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pts @ rot.T + g.normal(0.0, noise, pts.shape)


def box_and_table(yaw: float = 0.3, **kw: float) -> tuple[np.ndarray, np.ndarray]:
    """The points of :func:`box_on_table` split into the box's (the item) and the table's (obstacles)."""
    pts = box_on_table(yaw, **kw)
    on_table = in_box_frame(pts, yaw)[:, 2] < 0.003
    return pts[~on_table], pts[on_table]


def in_box_frame(points: np.ndarray, yaw: float) -> np.ndarray:
    """(..., 3) world points in the box's frame (x along its 10 cm, y along its 6 cm, z up)."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points, float) @ rot


def spans_the_6cm_side(grasps, opening: float, yaw: float, *, max_angle_deg: float = 20.0) -> np.ndarray:
    """(M,) bool: closing across the box's 6 cm, width within ``opening``, fingers on either side of the box.

    The closing line through the grasp centre must reach past both 6 cm-apart faces within half the
    opening on each side, and the centre must lie within the box's length and height.
    """
    size = np.asarray(BOX_SIZE)
    c = in_box_frame(grasps.positions, yaw)
    closing = in_box_frame(grasps.poses[:, :3, 0], yaw)
    across = np.abs(closing[:, 1]) >= np.cos(np.deg2rad(max_angle_deg))
    w = np.asarray(grasps.widths, float)
    fits = (w <= opening + 1e-9) & (w >= size[1] - 0.01)
    # where the two fingers are, along the closing line, half the opening from the centre
    reach = opening / 2 * np.abs(closing[:, 1])
    both_sides = (c[:, 1] + reach >= size[1] / 2) & (c[:, 1] - reach <= -size[1] / 2)
    on_box = (np.abs(c[:, 0]) <= size[0] / 2) & (c[:, 2] >= 0.0) & (c[:, 2] <= size[2])
    return across & fits & both_sides & on_box
