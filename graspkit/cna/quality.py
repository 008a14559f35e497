"""Grasp quality for CNA: cup-patch statistics, the seal term and the centre-of-mass term.

The thesis ranked CNA grasps by position only (Eq. 3.14).  Two physical effects it left out
decide a suction pick:

* **Seal.**  The 3.5 cm lip seals only on a patch that is flat, lies under the whole lip, and
  faces the approach.  :func:`patch_statistics` fits a plane to every candidate's patch at once
  (batched PCA over radius neighbourhoods) and measures its RMS residual and how much of the lip's
  ring is supported; :func:`seal_quality` turns them into ``q_seal`` in [0, 1].
* **Centre of mass.**  A cup whose axis passes far from the centre of mass carries a peel moment
  ``m g d`` that opens the seal.  :func:`com_offset` is ``d``, the distance from the segment's
  centroid to the cup axis.

References
----------
Thesis section 3.1.3 (Eq. 3.14), Table 3.2 (cup), section 5.3 (failures: texture, slip/drop).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..transforms import orthonormal_axis

__all__ = [
    "PatchStats",
    "patch_statistics",
    "neighbour_capacity",
    "seal_quality",
    "margin_factor",
    "com_offset",
    "thesis_penalty",
    "N_SECTORS",
]

#: Angular sectors of the lip ring used for the coverage measure.
N_SECTORS = 8
#: Finer sectors for the edge clearance (overestimates the distance to an edge by 1/cos(11.25 deg) at most).
CLEARANCE_SECTORS = 16


@dataclass(frozen=True)
class PatchStats:
    """Per-candidate statistics of the surface patch under the tool.

    Attributes
    ----------
    normal : (M, 3) float
        Unit normal of the patch's best-fit plane, oriented like the reference normals.
    centroid : (M, 3) float
        Mean of the patch points (m).
    rms : (M,) float
        RMS distance of the patch points to that plane (m).
    count : (M,) int
        Points in the patch.
    coverage : (M,) float
        Fraction of the ``N_SECTORS`` sectors of the ring ``[inner, 1] * radius`` holding a point.
    margin_coverage : (M,) float
        The same over the ring ``[radius, radius + margin]`` (1 where no margin was asked).
    clearance : (M,) float
        How far (m) the surface reaches from the centre in its worst direction: the least, over
        the angular sectors, of the farthest point in the sector (up to ``radius + margin``).
        The distance to the nearest edge, to within the sector width; a contact with clearance
        ``c`` still has surface under a contour of radius ``rho`` after a slip of ``c - rho``.
    step : (M,) float
        Largest distance (m) of a patch point to the patch plane: a knob, a step or a cap under
        the lip that the RMS would average away.
    spread : (M,) float
        ``4 lambda_mid / radius^2``: the patch's second moment across its narrowest in-plane
        direction, relative to a full disc's ``radius^2 / 4``.  1 for a full disc, ``w^2 / (3
        radius^2)`` for a strip of width ``w``, about 0.3 for a half disc.  It does not depend on
        how densely the patch is sampled.
    """

    normal: np.ndarray
    centroid: np.ndarray
    rms: np.ndarray
    count: np.ndarray
    coverage: np.ndarray
    margin_coverage: np.ndarray
    spread: np.ndarray
    step: np.ndarray
    clearance: np.ndarray


def neighbour_capacity(radius: float, spacing: float, n_points: int, *, cap: int = 256) -> int:
    """How many neighbours to ask the KD-tree for, so a radius patch is (nearly) never truncated.

    Parameters
    ----------
    radius : float
        Patch radius (m).
    spacing : float
        Typical point spacing (m): the voxel leaf, or the median neighbour distance.
    n_points : int
        Points in the tree (the answer never exceeds it).
    cap : int
        Upper bound (memory).

    Returns
    -------
    int
        ``k`` for ``cKDTree.query``: twice the points a flat disc of ``radius`` holds, plus 8.
    """
    per_disc = np.pi * radius**2 / max(spacing, 1e-4) ** 2
    return int(max(1, min(n_points, cap, int(np.ceil(2.0 * per_disc)) + 8)))


def patch_statistics(
    tree: cKDTree,
    points: np.ndarray,
    centers: np.ndarray,
    radius: float,
    *,
    k: int,
    reference_normals: np.ndarray,
    tangent_x: np.ndarray | None = None,
    margin: float = 0.0,
    inner: float = 0.5,
    height: float | None = None,
    weights: np.ndarray | None = None,
    centroid_only: bool = False,
) -> PatchStats | np.ndarray:
    """Batched plane fit and lip-ring coverage of the tool patches around ``centers``.

    A patch is the set of points inside the cylinder of radius ``radius`` and half-height
    ``height`` around the line through the centre along its reference normal: what lies under
    the cup's lip, including a knob or a step rising toward it (a sphere would miss those).

    Parameters
    ----------
    tree : scipy.spatial.cKDTree
        Tree over ``points`` (built once per call of the planner and shared by its stages).
    points : (N, 3) float
        The (downsampled) cloud, metres.
    centers : (M, 3) float
        Patch centres.
    radius : float
        Patch radius (m), e.g. the cup radius.
    k : int
        Most neighbours per patch (see :func:`neighbour_capacity`).
    reference_normals : (M, 3) float
        Axes of the patch cylinders (the extracted shape's normals); the fitted normals are
        flipped to agree with them.
    tangent_x : (M, 3) float, optional
        Direction that sector 0 starts from (projected onto each patch plane).  Passing the tool
        x axis makes the coverage independent of the cloud frame.  Default: an arbitrary
        perpendicular.
    margin : float
        Extra ring ``[radius, radius + margin]`` whose coverage is also measured (m); 0 skips it.
    inner : float
        Inner edge of the lip ring, as a fraction of ``radius``.
    height : float, optional
        Half-height (m) of the patch cylinder along the reference normal; default ``radius``.
    weights : (N,) float, optional
        Weight of each point in the plane fit, e.g. the number of raw points in its voxel, so
        that a voxel holding one stray noisy point does not count as much as a full one.
        Coverage counts points regardless of weight.
    centroid_only : bool
        Return only the ``(M, 3)`` weighted centroids of the patches (for mean-shift steps).

    Returns
    -------
    PatchStats, or (M, 3) float with ``centroid_only``
        Arrays of length ``M``.

    Notes
    -----
    One ``cKDTree.query`` with ``distance_upper_bound`` returns fixed-size ``(M, k)`` arrays
    (missing neighbours are ``inf``), so the covariances of all patches are one batched
    ``matmul`` and their eigenvectors one ``numpy.linalg.eigh`` call: no Python loop over
    candidates.
    """
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    m = len(centers)
    ref = np.asarray(reference_normals, dtype=np.float64).reshape(-1, 3)
    if m == 0:
        z = np.zeros(0)
        if centroid_only:
            return np.zeros((0, 3))
        return PatchStats(np.zeros((0, 3)), np.zeros((0, 3)), z, np.zeros(0, int), z, z, z, z, z)
    h = radius if height is None else float(height)
    outer = radius + max(margin, 0.0)
    k = int(max(1, min(k, len(points))))
    dist, idx = tree.query(centers, k=k, distance_upper_bound=float(np.hypot(outer, h)))
    dist = dist.reshape(m, k)
    idx = idx.reshape(m, k)
    found = np.isfinite(dist)
    padded = np.vstack([points, np.zeros((1, 3))])
    nb = padded[np.where(found, idx, len(points))]  # (M, k, 3)
    off = nb - centers[:, None, :]
    axial = np.einsum("mki,mi->mk", off, ref)
    lateral = np.sqrt(np.maximum(np.einsum("mki,mki->mk", off, off) - axial**2, 0.0))
    slab = found & (np.abs(axial) <= h)
    in_patch = slab & (lateral <= radius)

    w = in_patch.astype(np.float64)
    if weights is not None:
        wpad = np.append(np.asarray(weights, dtype=np.float64), 0.0)
        w = w * wpad[np.where(found, idx, len(points))]
    count = in_patch.sum(axis=1)
    wsum = np.maximum(w.sum(axis=1), 1e-300)[:, None]
    mean = np.matmul(w[:, None, :], nb)[:, 0, :] / wsum
    if centroid_only:
        return np.where((count > 0)[:, None], mean, centers)
    d = (nb - mean[:, None, :]) * np.sqrt(w)[:, :, None]
    cov = np.matmul(d.transpose(0, 2, 1), d) / wsum[:, :, None]
    evals, evecs = np.linalg.eigh(cov)
    normal = evecs[:, :, 0]
    flip = np.einsum("mi,mi->m", normal, ref) < 0
    normal[flip] *= -1
    degenerate = count < 3
    normal[degenerate] = ref[degenerate]
    rms = np.sqrt(np.maximum(evals[:, 0], 0.0))
    rms[degenerate] = np.inf
    spread = np.maximum(evals[:, 1], 0.0) * 4.0 / radius**2
    spread[degenerate] = 0.0
    resid = np.abs(np.einsum("mki,mi->mk", nb - mean[:, None, :], normal))
    step = np.where(in_patch, resid, 0.0).max(axis=1)
    step[degenerate] = np.inf

    # ring coverage, in the patch plane, sectors counted from tangent_x
    if tangent_x is None:
        hint = orthonormal_axis(normal)
    else:
        hint = np.asarray(tangent_x, dtype=np.float64).reshape(-1, 3)
    e1 = hint - np.einsum("mi,mi->m", hint, normal)[:, None] * normal
    n1 = np.linalg.norm(e1, axis=1, keepdims=True)
    e1 = np.where(n1 > 1e-9, e1 / np.maximum(n1, 1e-300), orthonormal_axis(normal))
    e2 = np.cross(normal, e1)
    ang = np.arctan2(np.einsum("mki,mi->mk", off, e2), np.einsum("mki,mi->mk", off, e1))
    sector = np.floor((ang + np.pi) * (N_SECTORS / (2 * np.pi))).astype(np.intp) % N_SECTORS
    rows = np.broadcast_to(np.arange(m)[:, None], (m, k))
    coverage = _sector_fraction(rows, sector, in_patch & (lateral >= inner * radius), m)
    if margin > 0:
        margin_coverage = _sector_fraction(rows, sector, slab & (lateral > radius) & (lateral <= outer), m)
    else:
        margin_coverage = np.ones(m)
    fine = np.floor((ang + np.pi) * (CLEARANCE_SECTORS / (2 * np.pi))).astype(np.intp) % CLEARANCE_SECTORS
    reach = np.zeros(m * CLEARANCE_SECTORS)
    sel = slab & (lateral <= outer)
    np.maximum.at(reach, (rows * CLEARANCE_SECTORS + fine)[sel], lateral[sel])
    clearance = reach.reshape(m, CLEARANCE_SECTORS).min(axis=1)
    return PatchStats(normal, mean, rms, count, coverage, margin_coverage, spread, step, clearance)


def _sector_fraction(rows: np.ndarray, sector: np.ndarray, sel: np.ndarray, m: int) -> np.ndarray:
    occ = np.zeros((m, N_SECTORS), dtype=bool)
    occ[rows[sel], sector[sel]] = True
    return occ.mean(axis=1)


def seal_quality(
    coverage: np.ndarray,
    rms: np.ndarray,
    deviation: np.ndarray,
    *,
    max_rms: float,
    max_deviation: float,
    margin_coverage: np.ndarray | None = None,
    spread: np.ndarray | None = None,
) -> np.ndarray:
    """Seal quality ``q_seal`` in [0, 1] of cup patches (1 = flat, fully supported, aligned).

    ``q_seal = coverage * min(spread, 1) * (1 - rms / max_rms) * (1 - deviation / max_deviation)
    * (1 + margin) / 2``, each factor clipped to [0, 1].  The margin factor rewards patches that
    stay sealed when the robot lands off target: pass the fraction of the expected error that the
    surface's clearance covers (see :func:`margin_factor`), or any [0, 1] measure.

    Parameters
    ----------
    coverage : (M,) float
        Lip-ring coverage in [0, 1].
    rms : (M,) float
        Patch RMS plane residual (m).
    deviation : (M,) float
        Angle (rad) between the patch normal and the extracted shape's normal (or the approach).
    max_rms, max_deviation : float
        The rejection limits (m, rad); at them the factor is 0.
    margin_coverage : (M,) float, optional
        Robustness to landing off target in [0, 1]; omitted = 1.
    spread : (M,) float, optional
        :attr:`PatchStats.spread`; omitted = 1.

    Returns
    -------
    (M,) float
    """
    planar = np.clip(1.0 - np.asarray(rms) / max_rms, 0.0, 1.0)
    aligned = np.clip(1.0 - np.asarray(deviation) / max(max_deviation, 1e-9), 0.0, 1.0)
    q = np.clip(coverage, 0.0, 1.0) * planar * aligned
    if margin_coverage is not None:
        q = q * (0.5 + 0.5 * np.clip(margin_coverage, 0.0, 1.0))
    if spread is not None:
        q = q * np.clip(spread, 0.0, 1.0)
    return q


def margin_factor(clearance: np.ndarray, contour: float, margin: float) -> np.ndarray:
    """How much of a landing error ``margin`` (m) the surface forgives, in [0, 1].

    ``clip((clearance - contour) / margin, 0, 1)``: 1 when the surface reaches ``margin`` beyond
    the sealing contour of radius ``contour`` in every direction.
    """
    if margin <= 0:
        return np.ones(np.shape(clearance))
    return np.clip((np.asarray(clearance) - contour) / margin, 0.0, 1.0)


def com_offset(positions: np.ndarray, approaches: np.ndarray, center_of_mass: np.ndarray) -> np.ndarray:
    """Distance (m) from the centre of mass to each tool axis (the peel-moment lever arm).

    Parameters
    ----------
    positions : (M, 3) float
        Contact points.
    approaches : (M, 3) float
        Unit approach directions (tool z).
    center_of_mass : (3,) float
        Estimate of the item's centre of mass (the segment's centroid).

    Returns
    -------
    (M,) float
        ``|| d - (d . a) a ||`` with ``d = com - p``: the offset projected on the tangent plane.
    """
    d = np.asarray(center_of_mass, dtype=np.float64)[None, :] - positions
    along = np.einsum("mi,mi->m", d, approaches)
    return np.linalg.norm(d - along[:, None] * approaches, axis=1)


def thesis_penalty(
    positions: np.ndarray,
    up: np.ndarray,
    x_axis: np.ndarray,
    *,
    w_x: float = 0.7,
    w_y: float = 0.7,
    w_z: float = 0.3,
) -> np.ndarray:
    """Thesis Eq. 3.14: ``S_i = w_x |x_av - x_i| + w_y |y_av - y_i| - w_z z_i`` (lower is better).

    "z" is measured along ``up`` and x/y along ``x_axis`` and ``up x x_axis``, so the score
    works in any frame.  ``z_i`` is taken relative to the mean height, which shifts every ``S_i``
    by the same constant (the ranking is the thesis's) and keeps scores independent of where the
    frame's origin is.

    Parameters
    ----------
    positions : (M, 3) float
        Grasp positions (m); the averages are over these grasps.
    up : (3,) float
        Unit vector against gravity.
    x_axis : (3,) float
        Unit horizontal direction of the score's x (perpendicular to ``up``).
    w_x, w_y, w_z : float
        Weights (thesis: 0.7, 0.7, 0.3).

    Returns
    -------
    (M,) float
        ``S_i`` in metres.

    References
    ----------
    Thesis section 3.1.3, Eq. 3.14.
    """
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return np.zeros(0)
    y_axis = np.cross(up, x_axis)
    x, y, z = p @ x_axis, p @ y_axis, p @ up
    return w_x * np.abs(x.mean() - x) + w_y * np.abs(y.mean() - y) - w_z * (z - z.mean())
