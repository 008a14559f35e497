"""Suction under pose error: the lip annulus on the observed surface, then the pull-off wrench.

References
----------
Mahler et al., "Dex-Net 3.0" (ICRA 2018): seal on the observed surface and the suction wrench.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import ndtr

from ..collision import ObstacleIndex, frame_coordinates, local_pairs
from ..grippers import GripperSpec
from .params import RobustParams

__all__ = ["suction_success"]

def _lip_layout(g: GripperSpec, p: RobustParams) -> tuple[np.ndarray, np.ndarray, float]:
    """Lip samples ``(J, I, 2)`` (hole outwards), their radii ``(I,)`` and the radial step."""
    r_in, r_out = g.cup_inner_diameter / 2, g.cup_outer_diameter / 2
    J, I = p.lip_directions, p.lip_radii
    dr = (r_out - r_in) / I
    radii = r_in + (np.arange(I) + 0.5) * dr
    th = 2 * np.pi * np.arange(J) / J
    ring = np.stack([np.cos(th)[:, None] * radii, np.sin(th)[:, None] * radii], axis=-1)
    return ring, radii, dr


def _height_maps(poses: np.ndarray, index: ObstacleIndex, half: float, cell: float, depth: float) -> np.ndarray:
    """Per grasp, the nearest surface along the approach on a ``(G, G)`` grid of the tool's x-y plane.

    Cells without a point are NaN; a missing cell between observed ones is filled from its neighbours."""
    M = len(poses)
    G = int(np.ceil(2 * half / cell))
    H = np.full(M * G * G, np.inf)
    # a cell's half extent along each tool axis: (cell / 2) sum_j |R_ji|, at most the half diagonal
    ex, ey, ez = (0.5 * index.cell * np.abs(poses[:, :3, :3]).sum(axis=1)).T[:, :, None]
    cx, cy, cz = frame_coordinates(poses, index.centres)
    top = G * cell - half  # the grid ends at G cells from -half: up to a cell past +half
    mi, ci = np.nonzero((cx >= -half - ex) & (cx <= top + ex) & (cy >= -half - ey) & (cy <= top + ey)
                        & (np.abs(cz) <= depth + ez))
    pi, qi = index.expand(mi, ci)
    if len(pi):
        x, y, z = local_pairs(poses, pi, index.points[qi])
        ix = np.floor((x + half) / cell).astype(np.intp)
        iy = np.floor((y + half) / cell).astype(np.intp)
        ok = (ix >= 0) & (ix < G) & (iy >= 0) & (iy < G) & (np.abs(z) <= depth)
        np.minimum.at(H, (pi[ok] * G + ix[ok]) * G + iy[ok], z[ok])
    H = H.reshape(M, G, G)
    H[~np.isfinite(H)] = np.nan
    pad = np.pad(H, ((0, 0), (1, 1), (1, 1)), constant_values=np.nan)
    nb = np.stack([pad[:, :-2, 1:-1], pad[:, 2:, 1:-1], pad[:, 1:-1, :-2], pad[:, 1:-1, 2:]])
    cnt = np.isfinite(nb).sum(axis=0)
    with np.errstate(invalid="ignore"):
        fill = np.nansum(nb, axis=0) / np.maximum(cnt, 1)
    return np.where(np.isnan(H) & (cnt >= 3), fill, H)


def _spacing(pts: np.ndarray, n: int = 1000, k: int = 6) -> float:
    """Median distance from a point to its ``k``-th neighbour (m), on an even subset of ``n`` points.

    On a surface of density rho that is ``sqrt(k / (pi rho))``: about 1.4 point spacings for k = 6,
    and it also spans the gaps between a scanner's lines, where the nearest neighbour does not."""
    if len(pts) <= k:
        return 0.0
    sub = pts[np.linspace(0, len(pts) - 1, min(n, len(pts))).astype(np.intp)]
    d, _ = cKDTree(pts).query(sub, k=k + 1)
    return float(np.median(d[:, k]))


def suction_success(poses: np.ndarray, index: ObstacleIndex, g: GripperSpec, up: np.ndarray, mass: float,
                    com: np.ndarray, dp: np.ndarray, dR: np.ndarray, p: RobustParams, *, spread: float = 0.0,
                    soft: float | None = None) -> dict[str, np.ndarray]:
    """Per-pose success ``(M, K)`` of suction grasps and its factors.

    ``mass`` (kg) is the item's mass, or with ``spread > 0`` the median of a log-normal prior on it
    (``spread`` the standard deviation of its log): the wrench factor is then the chance that the
    mass stays below the seal's critical mass divided by the safety factor, so an off-centre
    seal pays for the chance that the item is heavier than it looks.  ``soft`` is the chance that
    the item is soft (default ``p.soft_share``), which sets the chance that its surface leaks."""
    M, K = len(poses), len(dp)
    ring, radii, dr = _lip_layout(g, p)
    J, I = ring.shape[:2]
    cell = max(p.height_cell, _spacing(index.points))  # a sparse cloud needs larger cells
    half = g.cup_radius + np.linalg.norm(dp, axis=1).max(initial=0.0) + cell
    H = _height_maps(poses, index, half, cell, depth=0.03)
    G = H.shape[1]
    R = poses[:, :3, :3]
    b = np.einsum("mji,kj->mki", R, dp)  # the translation error in each nominal tool frame
    s3 = np.concatenate([ring.reshape(-1, 2), np.zeros((J * I, 1))], axis=1)
    q = np.einsum("kij,sj->ksi", dR, s3)[None] + b[:, :, None]  # (M, K, S, 3) lip points, nominal frame
    ix = np.floor((q[..., 0] + half) / cell).astype(np.intp)
    iy = np.floor((q[..., 1] + half) / cell).astype(np.intp)
    inside = (ix >= 0) & (ix < G) & (iy >= 0) & (iy < G)
    h = H[np.arange(M)[:, None, None], np.clip(ix, 0, G - 1), np.clip(iy, 0, G - 1)]
    h = np.where(inside, h, np.nan)
    present = np.isfinite(h)
    w = present.astype(np.float64)
    x, y, hz = q[..., 0], q[..., 1], np.where(present, h, 0.0)
    # weighted least-squares plane h = a x + b y + c through the observed lip points
    wx, wy = w * x, w * y
    A = np.stack([np.stack([(wx * x).sum(2), (wx * y).sum(2), wx.sum(2)], -1),
                  np.stack([(wx * y).sum(2), (wy * y).sum(2), wy.sum(2)], -1),
                  np.stack([wx.sum(2), wy.sum(2), w.sum(2)], -1)], -2) + 1e-12 * np.eye(3)
    rhs = np.stack([(wx * hz).sum(2), (wy * hz).sum(2), (w * hz).sum(2)], -1)
    coef = np.linalg.solve(A, rhs[..., None])[..., 0]
    fit = coef[..., 0, None] * x + coef[..., 1, None] * y + coef[..., 2, None]
    res = np.where(present, hz - fit, np.nan)
    n_present = present.sum(axis=2)
    rms = np.sqrt(np.nansum(res ** 2, axis=2) / np.maximum(n_present, 1))
    ok = (present & (np.abs(np.nan_to_num(res, nan=np.inf)) <= p.seal_tolerance)).reshape(M, K, J, I)
    band = np.cumprod(ok, axis=3).sum(axis=3)  # contiguous lip from the hole outwards, in samples
    leaks = (band == 0).sum(axis=2)
    nf = np.stack([-coef[..., 0], -coef[..., 1], np.ones((M, K))], axis=-1)
    nf /= np.linalg.norm(nf, axis=-1, keepdims=True)  # surface normal into the item, nominal frame
    tilt = np.degrees(np.arccos(np.clip(np.einsum("mki,ki->mk", nf, dR[:, :, 2]), -1.0, 1.0)))
    # the wrench at the seal
    r_in = g.cup_inner_diameter / 2
    r_mid = r_in + 0.5 * band * dr  # mid-line of each direction's sealed band
    area = 0.5 * (r_mid ** 2 * (band > 0)).sum(axis=2) * (2 * np.pi / J)
    F = p.vacuum_pressure_pa * area
    r_eff = np.where(band.sum(axis=2) > 0, (r_mid * (band > 0)).sum(axis=2) / np.maximum((band > 0).sum(axis=2), 1),
                     r_in)
    c_loc = np.stack([b[..., 0], b[..., 1], coef[..., 0] * b[..., 0] + coef[..., 1] * b[..., 1] + coef[..., 2]], -1)
    c_seal = poses[:, None, :3, 3] + np.einsum("mij,mkj->mki", R, c_loc)
    n_in = np.einsum("mij,mkj->mki", R, nf)
    # the load of a unit mass: pull along the surface normal (away from the cup), shear, peel, twist
    W1 = -(9.81 + p.lift_accel) * up
    N1 = n_in @ W1
    shear1 = np.linalg.norm(W1 - N1[..., None] * n_in, axis=-1)
    mom1 = np.cross(com - c_seal, W1)
    tw_s = np.einsum("mki,mki->mk", mom1, n_in)
    peel1 = np.linalg.norm(mom1 - tw_s[..., None] * n_in, axis=-1)
    tw1 = np.abs(tw_s)
    # every load grows linearly with the mass m and every capacity falls with the preload F - N1 m, so
    # each check holds below one critical mass: F / N1 (pull), F r / (2 peel1 + N1 r) (peel),
    # mu F / (shear1 + mu N1) (shear), mu F r / (tw1 + mu N1 r) (twist)
    mu, r = p.cup_friction, r_eff
    with np.errstate(divide="ignore", invalid="ignore"):
        crit = np.minimum.reduce([np.where(N1 > 0, F / N1, np.inf),
                                  F * r / np.maximum(2 * peel1 + N1 * r, 1e-300),
                                  mu * F / np.maximum(shear1 + mu * N1, 1e-300),
                                  mu * F * r / np.maximum(tw1 + mu * N1 * r, 1e-300)])
    crit = np.where(F > 0, crit, 0.0)
    use = mass / np.maximum(crit, 1e-300)  # load over capacity at the estimated mass
    if spread > 0:  # the chance that the item is light enough: the log-normal mass prior's CDF
        with np.errstate(divide="ignore"):
            z = np.log(np.maximum(crit, 1e-300) / (p.safety_factor * mass)) / spread
        f_wrench = ndtr(z)
    else:  # a known mass: full credit up to 1 / safety_factor of the capacity, none at full use
        f_wrench = np.clip((1.0 - use) / (1.0 - 1.0 / p.safety_factor), 0.0, 1.0)
    f_seal = np.clip(1.0 - (leaks - 1) / 2.0, 0.0, 1.0)  # one direction of missing data tolerated
    f_plan = np.clip(2.0 - 2.0 * rms / p.seal_tolerance, 0.0, 1.0)
    f_tilt = np.clip((p.max_seal_tilt_deg - tilt) / (0.2 * p.max_seal_tilt_deg), 0.0, 1.0)
    f_tilt = np.where(n_present >= 3, f_tilt, 0.0)
    tight = 1.0 - p.porous_chance(p.soft_share if soft is None else soft)  # the surface holds a vacuum (material unseen)
    return {"success": tight * f_seal * f_plan * f_tilt * f_wrench, "coverage": ok.mean(axis=(2, 3)),
            "overhang": 1.0 - present.mean(axis=2), "planarity": rms, "wrench_use": use}


