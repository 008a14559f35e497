"""Shape features of an item segment, for the learned planner selector.

No colour is used: extents, the quality of the largest plane and of a cylinder fit, curvature
statistics and point density.

References
----------
Thesis section 6.2 (future work: choose the planner from the data, not a spreadsheet).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..cloud.types import PointsLike, as_points
from .._validate import as_rng, check_up

__all__ = ["FEATURE_NAMES", "segment_features", "SOFTNESS_RAMPS", "softness"]

FEATURE_NAMES: tuple[str, ...] = (
    "extent_major_m",        # PCA extents, largest first
    "extent_middle_m",
    "extent_minor_m",
    "height_m",              # extent along up
    "plane_inlier_frac",     # largest plane (5 mm)
    "plane_tilt_rad",        # its normal's angle from up
    "plane_extent_minor_m",  # smaller in-plane extent of the plane's inliers
    "cyl_inlier_frac",       # best cylinder (5 mm)
    "cyl_radius_m",
    "curv_mean",
    "curv_p90",
    "log_points",
    "density_per_cm2",       # points per cm^2 of the footprint seen from above
)

_VOXEL = 0.004
_THRESH = 0.005


def segment_features(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), rng: Any = 0) -> np.ndarray:
    """The :data:`FEATURE_NAMES` vector of one item segment.

    Parameters
    ----------
    points : (N, 3) float
        The segment, metres (N >= 10).
    up : (3,) float
        Direction against gravity.
    rng : None, int or Generator
        Seed of the sample-consensus fits (default 0: features are deterministic).

    Returns
    -------
    (F,) float64
    """
    from ..cloud.filters import voxel_downsample
    from ..cloud.normals import estimate_normals
    from ..cloud.sac import fit

    pts = as_points(points, min_points=10)
    u = check_up(up)
    gen = as_rng(rng)
    n_raw = len(pts)
    down = voxel_downsample(pts, _VOXEL) if n_raw > 200 else pts
    if len(down) < 10:
        down = pts
    centred = down - down.mean(axis=0)
    evals, evecs = np.linalg.eigh(centred.T @ centred / len(down))
    proj = centred @ evecs[:, ::-1]
    extents = np.ptp(proj, axis=0)
    h = down @ u
    height = float(np.ptp(h))
    normals, curv = estimate_normals(down, k=min(15, len(down)), viewpoint=None, orient_to=u)
    ok = np.isfinite(normals).all(axis=1)
    plane, pmask, _ = fit(down, "plane", method="ransac", threshold=_THRESH, max_iterations=200, rng=gen)
    if plane is not None and pmask.sum() >= 3:
        plane_frac = float(pmask.mean())
        tilt = float(np.arccos(min(1.0, abs(float(np.dot(plane.normal, u))))))
        inl = down[pmask] - down[pmask].mean(axis=0)
        _, v = np.linalg.eigh(inl.T @ inl)
        plane_minor = float(np.ptp(inl @ v[:, 1]))
    else:
        plane_frac, tilt, plane_minor = 0.0, np.pi / 2, 0.0
    cyl_frac, cyl_r = 0.0, 0.0
    if ok.sum() >= 10:
        cyl, cmask, _ = fit(down[ok], "cylinder", method="ransac", threshold=_THRESH, max_iterations=200,
                            normals=normals[ok], rng=gen, radius_limits=(0.005, 0.15),
                            normal_distance_weight=0.02)
        if cyl is not None:
            cyl_frac, cyl_r = float(cmask.mean()), float(cyl.radius)
    c = curv[np.isfinite(curv)]
    curv_mean = float(c.mean()) if len(c) else 0.0
    curv_p90 = float(np.percentile(c, 90)) if len(c) else 0.0
    # footprint seen from above: occupied 1 cm cells in the plane perpendicular to up
    e1 = np.cross(u, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.cross(u, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    cells = np.unique(np.floor(np.column_stack([pts @ e1, pts @ e2]) / 0.01).astype(np.int64), axis=0)
    density = n_raw / max(len(cells), 1)
    return np.array([extents[0], extents[1], extents[2], height, plane_frac, tilt, plane_minor, cyl_frac, cyl_r,
                     curv_mean, curv_p90, np.log(n_raw), density], dtype=np.float64)


#: The geometric features of :func:`softness`, with the ramp (low, high) that maps each to [0, 1].
SOFTNESS_RAMPS: dict[str, tuple[float, float]] = {
    "roughness": (0.01, 0.03),       # median PCA surface variation (15 neighbours, 4 mm voxels)
    "plane_residual_m": (0.0015, 0.003),  # RMS residual of the best plane's 5 mm inliers
    "hole_fraction": (0.2, 0.5),     # empty 1 cm cells inside the footprint's convex hull
}


def softness(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), rng: Any = 0) -> tuple[float, dict[str, float]]:
    """How soft or porous a segment looks by geometry alone, in [0, 1].

    Three features, each mapped to [0, 1] by a linear ramp (:data:`SOFTNESS_RAMPS`, judgement
    values: a rigid face under 1 mm of sensor noise sits at the low end, a wrinkled cloth or a
    mesh bag at the high end).  The score is ``max(min(roughness, plane residual), holes)``:
    roughness alone also rises with sensor noise and sharp edges, and the plane residual alone
    with any curved face (a can), so a surface counts as soft only when it is both rough and off
    its best plane; holes count on their own.

    * ``roughness``: the median surface variation ``l0 / (l0 + l1 + l2)`` of the PCA over each
      point's 15 neighbours, on 4 mm voxels: wrinkles, folds and fluff.
    * ``plane_residual_m``: the RMS distance of the best plane's inliers (5 mm) to it: a flat
      rigid face fits to within the noise; cloth and bags spread over the whole threshold.
    * ``hole_fraction``: the share of 1 cm cells inside the convex hull of the footprint (the
      segment seen along ``up``) that hold no point: mesh, netting, perforations and the
      dropouts of fuzzy or dark porous material.

    Parameters
    ----------
    points : (N, 3) float
        The segment, metres (N >= 10).
    up : (3,) float
    rng : None, int or Generator
        Seeds the plane fit (default 0: deterministic).

    Returns
    -------
    score : float
        In [0, 1].
    features : dict of str to float
        The three raw features.
    """
    from scipy.spatial import Delaunay, QhullError

    from ..cloud.filters import voxel_downsample
    from ..cloud.normals import estimate_normals
    from ..cloud.sac import fit
    from ..transforms import orthonormal_axis

    pts = as_points(points, min_points=10)
    u = check_up(up)
    down = voxel_downsample(pts, _VOXEL) if len(pts) > 200 else pts
    if len(down) < 10:
        down = pts
    _, curv = estimate_normals(down, k=min(15, len(down)), viewpoint=None, orient_to=u)
    c = curv[np.isfinite(curv)]
    rough = float(np.median(c)) if len(c) else 0.0
    plane, mask, _ = fit(down, "plane", method="ransac", threshold=_THRESH, max_iterations=200, rng=as_rng(rng))
    if plane is not None and mask.sum() >= 3:
        resid = float(np.sqrt(np.mean((down[mask] @ plane.normal + plane.d) ** 2)))
    else:
        resid = _THRESH
    e1 = orthonormal_axis(u)
    uv = np.column_stack([pts @ e1, pts @ np.cross(u, e1)])
    cells = np.unique(np.floor(uv / 0.01).astype(np.int64), axis=0)
    holes = 0.0
    if len(cells) >= 4:
        lo, hi = cells.min(axis=0), cells.max(axis=0)
        gi, gj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
        grid = np.column_stack([gi.ravel(), gj.ravel()])
        try:
            inside = Delaunay(cells.astype(np.float64)).find_simplex(grid.astype(np.float64)) >= 0
        except QhullError:
            inside = np.ones(len(grid), dtype=bool)
        occupied = np.zeros(tuple(hi - lo + 1), dtype=bool)
        occupied[cells[:, 0] - lo[0], cells[:, 1] - lo[1]] = True
        n_in = int(inside.sum())
        if n_in:
            holes = float(1.0 - occupied.ravel()[inside].sum() / n_in)
    feats = {"roughness": rough, "plane_residual_m": resid, "hole_fraction": max(holes, 0.0)}
    r = {k: float(np.clip((feats[k] - a) / (b - a), 0.0, 1.0)) for k, (a, b) in SOFTNESS_RAMPS.items()}
    return max(min(r["roughness"], r["plane_residual_m"]), r["hole_fraction"]), feats
