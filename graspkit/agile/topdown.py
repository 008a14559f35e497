"""Top-down hand frames: approaches along ``-up``, closing across the item's local minor extent.

The thesis's AGILE samples approaches in the plane orthogonal to the curvature axis of each
local frame (:mod:`.candidates`), so most of its hands come along the local surface normal.  In a
tote those tilted approaches sweep the Pincher's 35 cm fingers through the walls and the floor.
These frames add hands that come from above:

1. the samples are grouped by their cell of side ``spacing`` in the plane orthogonal to ``up``;
   the highest sample of each cell (the first surface a hand from above meets) is kept;
2. around each kept sample, the points within ``radius`` and no more than ``band`` below it
   (the material a hand from above closes on first) give the horizontal covariance (one radius
   search and ``bincount`` sums over all samples); its minor axis is the narrow side of the item
   there.  Where that side is too wide for the opening (a standard deviation above
   ``max_width / sqrt(12)``, that of a bar exactly ``max_width`` wide, times 1.2), as on a
   table or a tote floor, the fingers would land on the material: the sample gets no frame;
3. each sample gets ``num_yaws`` closing directions in the horizontal plane, starting at the
   minor axis and ``pi / num_yaws`` apart, as frames whose normal is ``up`` and whose binormal is
   the closing direction.  :func:`graspkit.agile.candidates.generate_hands` at ``theta = 0``
   then searches the hand with approach ``-up`` and closing along that direction (other
   ``theta`` tilt the approach in the closing plane).

References
----------
Thesis section 3.1.2 (AGILE's hand sample set) and section 4.1.3 (picks from a tote, top-down).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .frames import LocalFrames

__all__ = ["horizontal_basis", "top_samples", "top_frames", "concat_frames"]


def horizontal_basis(up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(u1, u2)`` spanning the plane orthogonal to the unit vector ``up``."""
    u = np.asarray(up, dtype=np.float64)
    helper = np.eye(3)[int(np.argmin(np.abs(u)))]
    u1 = np.cross(u, helper)
    u1 /= np.linalg.norm(u1)
    return u1, np.cross(u, u1)


def top_samples(points: np.ndarray, up: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of the highest point (along ``up``) in each horizontal cell of side ``spacing`` (m), sorted."""
    pts = np.asarray(points, dtype=np.float64)
    if not len(pts):
        return np.zeros(0, dtype=np.int64)
    u1, u2 = horizontal_basis(up)
    key = np.floor(np.stack([pts @ u1, pts @ u2], axis=1) / spacing).astype(np.int64)
    height = pts @ np.asarray(up, dtype=np.float64)
    order = np.lexsort((-height, key[:, 1], key[:, 0]))
    k = key[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(k[1:] != k[:-1], axis=1)
    return np.sort(order[first])


def top_frames(samples: np.ndarray, points: np.ndarray, up: np.ndarray, *, radius: float, num_yaws: int,
               max_width: float, band: float, tree: cKDTree | None = None) -> LocalFrames:
    """Frames of the top-down hands around ``samples``, ``num_yaws`` per sample.

    Parameters
    ----------
    samples : (S, 3) float
        Hand centres (m), typically from :func:`top_samples`.
    points : (N, 3) float
        The item's points that give the local horizontal extent (m).
    up : (3,) float
        Unit direction against gravity.
    radius : float
        Neighbourhood of the extent (m).
    num_yaws : int
        Closing directions per sample, the first along the minor horizontal axis.
    max_width : float
        The hand's opening (m).
    band : float
        Depth below the sample of the material that counts (m).
    tree : cKDTree, optional
        A KD-tree of ``points`` to reuse.

    Returns
    -------
    LocalFrames
        ``S * num_yaws`` frames, sample-major: normal ``up``, binormal the closing direction,
        axis ``binormal x up``; curvatures zero; a sample with fewer than 3 neighbours in the
        band, or one too wide across, is invalid.
    """
    sp = np.asarray(samples, dtype=np.float64).reshape(-1, 3)
    u = np.asarray(up, dtype=np.float64)
    s = len(sp)
    u1, u2 = horizontal_basis(u)
    tree = tree if tree is not None else cKDTree(points)
    pairs = cKDTree(sp).sparse_distance_matrix(tree, radius, output_type="ndarray")
    row, col = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    d = np.asarray(points, dtype=np.float64)[col] - sp[row]
    near = d @ u >= -band
    row, d = row[near], d[near]
    a, b = d @ u1, d @ u2
    n = np.bincount(row, minlength=s).astype(np.float64)
    safe = np.maximum(n, 1.0)
    ma, mb = np.bincount(row, a, s) / safe, np.bincount(row, b, s) / safe
    saa = np.bincount(row, a * a, s) / safe - ma * ma
    sbb = np.bincount(row, b * b, s) / safe - mb * mb
    sab = np.bincount(row, a * b, s) / safe - ma * mb
    major = 0.5 * np.arctan2(2 * sab, saa - sbb)  # direction of the largest horizontal spread
    yaw = (major + np.pi / 2)[:, None] + np.arange(num_yaws)[None, :] * (np.pi / num_yaws)  # (S, Y)
    c = np.cos(yaw)[..., None] * u1 + np.sin(yaw)[..., None] * u2  # closing directions (S, Y, 3)
    c = c.reshape(-1, 3)
    normals = np.broadcast_to(u, c.shape).copy()
    axes = np.cross(c, u)
    minor_var = 0.5 * (saa + sbb) - np.sqrt((0.5 * (saa - sbb)) ** 2 + sab ** 2)
    narrow = np.sqrt(np.maximum(minor_var, 0.0)) <= 1.2 * max_width / np.sqrt(12.0)
    valid = np.repeat((n >= 3) & narrow, num_yaws)
    return LocalFrames(np.repeat(sp, num_yaws, axis=0), normals, axes, c, np.zeros((len(c), 2)), valid)


def concat_frames(a: LocalFrames, b: LocalFrames) -> LocalFrames:
    """The frames of ``a`` followed by those of ``b``."""
    return LocalFrames(*(np.concatenate([getattr(a, f), getattr(b, f)]) for f in
                         ("points", "normals", "axes", "binormals", "curvatures", "valid")))
