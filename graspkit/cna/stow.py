"""Stow mode: Planar / wall classification of normals, basis frames, and the wall-distance test.

In the stow task items lie pressed against the tote's walls.  The thesis divides the tote into
South (W1), North (W2), East (W3), West (W4) and Planar grasp orientations (Fig. 3.8).  A normal
is classified from the components of a quaternion against a tilt threshold C; a tilted surface
gets a basis frame "about 45 degrees from the surface of each wall", with options of +-30 degrees,
and a tilted grasp is kept only if it is not too close to the walls.

How graspkit reads those sentences (the thesis gives the rules but not its frames):

* **The quaternion.**  ``q`` is the smallest rotation turning the straight-down approach
  ``-up`` into the surface's approach ``-n``, written in the tote frame (east, north, up).  Its
  vector part is ``sin(tilt / 2) * (up x n) / |up x n|``: horizontal, with components
  ``q_e`` (east) and ``q_n`` (north).
* **Planar** when ``sqrt(q_e^2 + q_n^2) = sin(tilt / 2) <= C``.
* Otherwise the dominant component names the wall the approach heads for, which is the wall the
  item leans on: a surface facing north (``q_e < 0``) belongs to an item against the south wall,
  **W1**; ``q_e > 0`` is **W2** (north), ``q_n < 0`` **W3** (east), ``q_n > 0`` **W4** (west).
  This is the thesis's "``W_1 := q_w, q_z > C`` ... ``q_z ~ 0``" pattern with our two horizontal
  components in place of the thesis's symbols.
* **Basis frames.**  For wall ``k`` with outward direction ``w_k`` the basis approach is tilted
  ``basis_tilt_deg`` (45) from the vertical toward the wall, ``cos(b) (-up) + sin(b) w_k``, so
  the tool body leans *away* from the wall, into the tote.  The options turn it by
  ``+-option_step_deg`` (30) about the wall's horizontal axis: tilts 15, 45 and 75 degrees.  The
  options within ``option_tolerance_deg`` of the surface's ``-n`` become grasps.
* **Too close to a wall.**  The tool's body, the segment from the contact back along the
  approach for ``clearance_length`` (cut at the tote's rim), must stay ``wall_margin`` inside the
  four walls.  That is the thesis's "simple threshold", made geometric: it drops a grasp that
  would put the gripper between the item and the wall, and keeps one that leans into the tote.

References
----------
Thesis section 3.1.3 (Figure 3.8, the W1-W4 classification, Eqs. 3.12-3.13).
"""

from __future__ import annotations

import numpy as np

from ..workspace import Tote
from .params import StowParams

__all__ = [
    "PLANAR",
    "SOUTH",
    "NORTH",
    "EAST",
    "WEST",
    "tilt_quaternion_components",
    "classify_walls",
    "wall_directions",
    "basis_options",
    "wall_clearance",
]

PLANAR, SOUTH, NORTH, EAST, WEST = 0, 1, 2, 3, 4


def tilt_quaternion_components(
    normals: np.ndarray, up: np.ndarray, east: np.ndarray, north: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Components of the quaternion turning the vertical approach into ``-normal``.

    Parameters
    ----------
    normals : (M, 3) float
        Unit outward surface normals.
    up, east, north : (3,) float
        Unit tote axes (``north = up x east``).

    Returns
    -------
    q_w, q_e, q_n : (M,) float each
        Scalar part and the east and north components of the vector part.
    """
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    cos_t = np.clip(n @ up, -1.0, 1.0)
    axis = np.cross(up, n)  # = sin(tilt) * unit axis
    s = np.linalg.norm(axis, axis=1)
    half_sin = np.sqrt(np.maximum(0.0, (1.0 - cos_t) / 2.0))
    scale = np.where(s > 1e-12, half_sin / np.maximum(s, 1e-300), 0.0)
    q_vec = axis * scale[:, None]
    q_w = np.sqrt(np.maximum(0.0, (1.0 + cos_t) / 2.0))
    return q_w, q_vec @ east, q_vec @ north


def classify_walls(
    normals: np.ndarray, up: np.ndarray, east: np.ndarray, north: np.ndarray, threshold_c: float
) -> np.ndarray:
    """Planar (0) or wall W1-W4 (1 south, 2 north, 3 east, 4 west) for each normal.

    Parameters
    ----------
    normals : (M, 3) float
        Unit outward normals.
    up, east, north : (3,) float
        Unit tote axes.
    threshold_c : float
        Threshold C on ``sin(tilt / 2)``.

    Returns
    -------
    (M,) int
        Codes indexing :data:`graspkit.cna.params.WALL_NAMES`.

    References
    ----------
    Thesis section 3.1.3, the W1-W4 classification of Figure 3.8.
    """
    _, q_e, q_n = tilt_quaternion_components(normals, up, east, north)
    codes = np.full(len(q_e), PLANAR, dtype=np.int64)
    tilted = np.hypot(q_e, q_n) > threshold_c
    along_e = np.abs(q_e) >= np.abs(q_n)
    codes[tilted & along_e & (q_e < 0)] = SOUTH
    codes[tilted & along_e & (q_e >= 0)] = NORTH
    codes[tilted & ~along_e & (q_n < 0)] = EAST
    codes[tilted & ~along_e & (q_n >= 0)] = WEST
    return codes


def wall_directions(east: np.ndarray, north: np.ndarray) -> np.ndarray:
    """``(5, 3)`` outward horizontal direction of each class (row 0, Planar, is zero)."""
    return np.stack([np.zeros(3), -north, north, east, -east])


def basis_options(
    codes: np.ndarray, normals: np.ndarray, up: np.ndarray, east: np.ndarray, north: np.ndarray,
    params: StowParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Approaches of the basis frames (and their options) that fit each tilted normal.

    Parameters
    ----------
    codes : (M,) int
        Classes from :func:`classify_walls`.
    normals : (M, 3) float
        Unit outward normals.
    up, east, north : (3,) float
        Unit tote axes.
    params : StowParams
        ``basis_tilt_deg``, ``option_step_deg``, ``option_tolerance_deg``.

    Returns
    -------
    rows : (G,) int
        Which normal each grasp belongs to (Planar normals: one row, approach ``-n``).
    approaches : (G, 3) float
        Unit approaches: ``-n`` for Planar, the basis option for wall classes.
    deviation : (G,) float
        Angle (rad) between each approach and ``-n``.
    """
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    m = len(n)
    step = np.deg2rad(params.option_step_deg)
    tilts = np.deg2rad(params.basis_tilt_deg) + np.array([-step, 0.0, step])
    tilts = tilts[(tilts >= 0) & (tilts <= np.pi / 2)]
    walls = wall_directions(east, north)[codes]  # (M, 3)
    # (M, T, 3) options: cos(b) (-up) + sin(b) w
    opts = -np.cos(tilts)[None, :, None] * up[None, None, :] + np.sin(tilts)[None, :, None] * walls[:, None, :]
    dev = np.arccos(np.clip(np.einsum("mti,mi->mt", opts, -n), -1.0, 1.0))
    keep = (dev <= np.deg2rad(params.option_tolerance_deg)) & (codes != PLANAR)[:, None]
    r_w, t_w = np.nonzero(keep)
    planar = np.flatnonzero(codes == PLANAR)
    rows = np.concatenate([planar, r_w])
    approaches = np.concatenate([-n[planar], opts[r_w, t_w]]) if m else np.zeros((0, 3))
    deviation = np.concatenate([np.zeros(len(planar)), dev[r_w, t_w]])
    order = np.argsort(rows, kind="stable")
    return rows[order], approaches.reshape(-1, 3)[order], deviation[order]


def wall_clearance(
    positions: np.ndarray, approaches: np.ndarray, up: np.ndarray, tote: Tote, length: float
) -> np.ndarray:
    """Least distance (m) from each tool segment to the tote's four walls (negative = through).

    The segment runs from the contact ``p`` back along ``-approach`` for ``length`` metres, cut
    where it rises above the tote's rim (walls stop there).  Distances are horizontal, to the
    inner faces; the least over both ends of the segment is the least over the segment, since the
    distance to a plane is linear along it.

    Parameters
    ----------
    positions : (M, 3) float
        Contacts in the cloud frame.
    approaches : (M, 3) float
        Unit approaches (tool z).
    up : (3,) float
        Unit vector against gravity.
    tote : graspkit.workspace.Tote
        The tote's inner box.
    length : float
        Length of the tool body checked (m).

    Returns
    -------
    (M,) float
    """
    east, north = tote.axes(up)
    o = np.asarray(tote.origin, dtype=np.float64)
    half_e, half_n, height = tote.size[0] / 2, tote.size[1] / 2, tote.size[2]
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3) - o
    a = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    rise = -(a @ up)  # height gained per metre travelled back along -a
    h0 = p @ up
    t_end = np.full(len(p), float(length))
    climbing = rise > 1e-9
    t_rim = np.where(climbing, (height - h0) / np.maximum(rise, 1e-9), np.inf)
    t_end = np.clip(np.minimum(t_end, t_rim), 0.0, None)
    ends = np.stack([p, p - t_end[:, None] * a])  # (2, M, 3)
    e, nn = ends @ east, ends @ north
    d = np.minimum.reduce([half_e - e, half_e + e, half_n - nn, half_n + nn])  # (2, M)
    return d.min(axis=0)
