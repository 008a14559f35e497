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
from ..robust.softness import SOFTNESS_RAMPS, softness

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
