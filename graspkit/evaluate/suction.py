"""Vacuum-cup outcome model, batched over poses: seal on the true surface, then the wrench.

For each pose, rays along the approach sample the cup's lip annulus (between the 2 cm hole and the
3.5 cm rim) and the disc of the hole.  The cup stops at the first surface it meets.  The lip seals
when, along every direction from the hole, a contiguous band of lip at least ``min_lip_width`` wide
lies on one plane of the item within ``planarity_tol`` and that plane is within ``max_tilt_deg`` of
the cup.  A narrow face can seal on a contour smaller than the rim.  The sealed contour sets the
vacuum force (pressure times the area inside the lip's mid-line).  The weight then acts at the
centre of mass.  Its pull and peel moment load the lip like an elastic ring; the lip lifts off where
its preload reaches zero.  Shear and twist are resisted by lip friction.

References
----------
Thesis sections 3.2.1 (Table 3.2), 4.1.1, 4.1.3 and 5.3.
"""

from __future__ import annotations

import numpy as np

from ..grippers import GripperSpec
from . import reasons as R
from .params import OutcomeParams
from .world import ITEM, OTHER, SUPPORT, World


__all__ = ["evaluate_suction", "lip_samples"]


def lip_samples(gripper: GripperSpec, params: OutcomeParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sample layout of the cup in the tool's x-y plane.

    Returns
    -------
    ring : (J, I, 2) float
        Lip cell centres, J directions by I radial cells from the hole outwards (m).
    disc : (D, 2) float
        Samples inside the hole (m).
    theta : (J,) float
        Directions (rad).
    dr : float
        Radial cell size (m).
    """
    r_hole = gripper.cup_inner_diameter / 2
    r_out = gripper.cup_outer_diameter / 2
    J, I = params.cup_directions, params.cup_radial_cells
    theta = 2 * np.pi * np.arange(J) / J
    dr = (r_out - r_hole) / I
    radii = r_hole + (np.arange(I) + 0.5) * dr
    c, s = np.cos(theta), np.sin(theta)
    ring = np.stack([c[:, None] * radii[None], s[:, None] * radii[None]], axis=-1)
    k = 6
    phi = 2 * np.pi * np.arange(k) / k
    disc = np.concatenate([[[0.0, 0.0]], 0.5 * r_hole * np.stack([np.cos(phi), np.sin(phi)], axis=-1)])
    return ring, disc, theta, dr


def _weighted_plane(points: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched weighted least-squares planes: centroids (M,3) and unit normals (M,3)."""
    ws = np.maximum(w.sum(axis=1), 1e-12)
    c = np.matmul(w[:, None, :], points)[:, 0] / ws[:, None]
    d = np.where(w[..., None] > 0, points - c[:, None], 0.0)
    cov = np.matmul((d * w[..., None]).transpose(0, 2, 1), d) / ws[:, None, None]
    _, vecs = np.linalg.eigh(cov + 1e-18 * np.eye(3))
    return c, vecs[..., 0]


def evaluate_suction(world: World, poses: np.ndarray, gripper: GripperSpec, params: OutcomeParams
                     ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Outcome codes and numbers of vacuum grasps.

    Parameters
    ----------
    world : World
        Item, support and other items.
    poses : (M, 4, 4) float
        Tool poses (z = approach into the surface, origin at the lip centre), world frame.
    gripper : GripperSpec
        A suction gripper (``cup_outer_diameter``, ``cup_inner_diameter``, ``tool_length``).
    params : OutcomeParams
        Model constants.

    Returns
    -------
    code : (M,) int
        Detail codes of :mod:`graspkit.evaluate.reasons` (0 = lifted).
    metrics : dict of str to (M,) float
        ``tilt_deg``, ``min_width_mm``, ``seal_area_cm2``, ``vacuum_n``, ``pull_n``, ``peel_nm``,
        ``peel_cap_nm``, ``shear_n``, ``shear_cap_n``, ``twist_nm``, ``twist_cap_nm``,
        ``com_offset_cm``, ``gap_mm``, ``margin`` (>= 1 holds) and ``body`` (first body met).
    """
    M = len(poses)
    ring, disc, theta, dr = lip_samples(gripper, params)
    J, I = ring.shape[:2]
    r_hole = gripper.cup_inner_diameter / 2
    r_out = gripper.cup_outer_diameter / 2
    local = np.concatenate([ring.reshape(-1, 2), disc])  # (K, 2)
    X, Y, Z, p = poses[:, :3, 0], poses[:, :3, 1], poses[:, :3, 2], poses[:, :3, 3]
    back = params.approach_distance + gripper.tool_length
    origins = (p[:, None] + local[None, :, 0, None] * X[:, None] + local[None, :, 1, None] * Y[:, None]
               - back * Z[:, None])
    dirs = np.broadcast_to(Z[:, None], origins.shape)
    dist, body, _ = world.cast(origins, dirs, normals=False)
    s = dist - back  # along the approach, 0 at the pose, > 0 beyond it
    pts = origins + np.where(np.isfinite(dist), dist, 0.0)[..., None] * dirs
    is_item = body == ITEM
    is_obs = (body == SUPPORT) | (body == OTHER)
    s_item = np.where(is_item, s, np.inf).min(axis=1)
    s_obs_all = np.where(is_obs, s, np.inf)
    k_obs = s_obs_all.argmin(axis=1)
    s_obs = s_obs_all[np.arange(M), k_obs]
    obs_body = body[np.arange(M), k_obs]
    s_stop = np.minimum(s_item, s_obs)

    tol = params.planarity_tol
    tan_tilt = np.tan(np.radians(params.max_tilt_deg))
    ring_s = s[:, : J * I].reshape(M, J, I)
    ring_item = is_item[:, : J * I].reshape(M, J, I)
    ring_pts = pts[:, : J * I].reshape(M, J, I, 3)
    cand = ring_item & (ring_s <= s_item[:, None, None] + 2 * r_out * tan_tilt + tol)
    flat_pts = np.where(cand[..., None], ring_pts, 0.0).reshape(M, J * I, 3)
    contact = cand
    for _ in range(2):  # fit, keep the points on the plane, refit
        w = contact.reshape(M, J * I).astype(np.float64)
        c, n = _weighted_plane(flat_pts, w)
        res = np.matmul((ring_pts - c[:, None, None]).reshape(M, -1, 3), n[:, :, None]).reshape(M, J, I)
        contact = cand & (np.abs(res) <= tol)
    n = np.where((np.einsum("md,md->m", n, Z) > 0)[:, None], -n, n)  # towards the cup
    n_contact = contact.reshape(M, -1).sum(axis=1)
    tilt = np.degrees(np.arccos(np.clip(-np.einsum("md,md->m", n, Z), -1.0, 1.0)))
    band = np.cumprod(contact, axis=2).astype(bool)  # contiguous contact from the hole outwards
    k = band.sum(axis=2)  # (M, J)
    width = k * dr
    min_width = width.min(axis=1)
    disc_item = is_item[:, J * I:]
    hole_open = ~disc_item.all(axis=1)
    if world.props.has_label:
        lab = world.in_label(ring_pts) & band
        label_edge = lab.any(axis=(1, 2)) & (band & ~lab).any(axis=(1, 2))
    else:
        label_edge = np.zeros(M, dtype=bool)

    # force: pressure over the area inside the lip's mid-line
    r_edge = r_hole + width
    r_mid = 0.5 * (r_hole + r_edge)
    area = 0.5 * (r_mid ** 2).sum(axis=1) * (2 * np.pi / J)
    f_vac = params.vacuum_pressure_pa * area
    # seal contour in the fitted plane
    u = X - np.einsum("md,md->m", X, n)[:, None] * n
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
    v = np.cross(n, u)
    zn = np.einsum("md,md->m", Z, n)
    lam = np.einsum("md,md->m", c - p, n) / np.where(np.abs(zn) > 1e-9, zn, -1e-9)
    p_axis = p + lam[:, None] * Z
    q = (p_axis[:, None] + r_edge[..., None] * (np.cos(theta)[None, :, None] * u[:, None]
                                                 + np.sin(theta)[None, :, None] * v[:, None]))
    c_seal = q.mean(axis=1)
    q2 = np.stack([np.einsum("mjd,md->mj", q - c_seal[:, None], u), np.einsum("mjd,md->mj", q - c_seal[:, None], v)],
                  axis=-1)
    g_eff = params.gravity + params.lift_accel
    f_g = np.array([0.0, 0.0, -world.mass * g_eff])
    arm = world.com[None] - c_seal
    moment = np.cross(arm, f_g[None])
    m_n = np.einsum("md,md->m", moment, n)
    m_t = moment - m_n[:, None] * n
    pull = -(f_g[None] @ n.T).ravel()  # F_g . (-n)
    normal_load = f_vac - pull
    wv = -np.cross(n, m_t)
    w2 = np.stack([np.einsum("md,md->m", wv, u), np.einsum("md,md->m", wv, v)], axis=-1)
    S = np.einsum("mja,mjb->mab", q2, q2) + 1e-12 * np.eye(2)
    g = np.linalg.solve(S, w2[..., None])[..., 0]
    drop = np.einsum("mja,ma->mj", q2, g).max(axis=1)  # largest preload loss on the lip (N)
    preload = np.maximum(normal_load, 0.0) / J
    peel_ratio = np.where(preload > 0, drop / np.maximum(preload, 1e-12), np.inf)
    m_t_norm = np.linalg.norm(m_t, axis=1)
    peel_cap = np.where(peel_ratio > 0, m_t_norm / np.maximum(peel_ratio, 1e-12), np.inf)
    shear = np.linalg.norm(f_g[None] - (f_g[None] @ n.T).ravel()[:, None] * n, axis=1)
    shear_cap = params.cup_friction * np.maximum(normal_load, 0.0)
    r_mean = np.linalg.norm(q - c_seal[:, None], axis=2).mean(axis=1)
    twist = np.abs(m_n)
    twist_cap = params.cup_friction * np.maximum(normal_load, 0.0) * r_mean
    off = arm - np.einsum("md,md->m", arm, n)[:, None] * n

    code = np.zeros(M, dtype=np.int64)
    checks = [  # first failing check wins, in the order the robot meets them
        (np.isinf(s_stop) | ((s_stop > params.vacuum_reach) & np.isinf(s_item)), R.S_NO_SURFACE),
        (s_stop > params.vacuum_reach, R.S_SHORT),
        (s_obs < s_item - params.contact_tol, R.S_COLLIDE),
        (np.full(M, world.props.porous), R.S_POROUS),
        (n_contact < 3, R.S_OPEN),
        (tilt > params.max_tilt_deg, R.S_TILT),
        (min_width < params.min_lip_width - 1e-9, R.S_OPEN),
        (hole_open, R.S_HOLE),
        (label_edge, R.S_LABEL),
        (np.full(M, world.props.deformable) & (world.mass * g_eff > params.soft_vacuum_hold_n), R.S_SOFT),
        (normal_load <= 0, R.S_PULL),
        (peel_ratio > 1, R.S_PEEL),
        (shear > shear_cap, R.S_SHEAR),
        (twist > twist_cap, R.S_TWIST),
    ]
    for failed, c_ in reversed(checks):
        code = np.where(failed, c_, code)
    with np.errstate(divide="ignore", invalid="ignore"):
        margin = np.minimum.reduce([
            np.where(pull > 0, f_vac / np.maximum(pull, 1e-12), np.inf),
            np.where(peel_ratio > 0, 1 / np.maximum(peel_ratio, 1e-12), np.inf),
            np.where(shear > 0, shear_cap / np.maximum(shear, 1e-12), np.inf),
            np.where(twist > 0, twist_cap / np.maximum(twist, 1e-12), np.inf),
        ])
    seal_ok = code == 0
    seal_ok |= np.isin(code, (R.S_SOFT, R.S_PULL, R.S_PEEL, R.S_SHEAR, R.S_TWIST))
    metrics = {
        "gap_mm": np.where(np.isfinite(s_item), s_item * 1e3, np.nan),
        "reach_mm": np.full(M, params.vacuum_reach * 1e3),
        "tilt_deg": tilt,
        "max_tilt_deg": np.full(M, params.max_tilt_deg),
        "min_width_mm": min_width * 1e3,
        "need_mm": np.full(M, params.min_lip_width * 1e3),
        "seal_area_cm2": np.where(seal_ok, area * 1e4, 0.0),
        "vacuum_n": np.where(seal_ok, f_vac, 0.0),
        "pull_n": pull,
        "peel_nm": m_t_norm,
        "peel_cap_nm": peel_cap,
        "shear_n": shear,
        "shear_cap_n": shear_cap,
        "twist_nm": twist,
        "twist_cap_nm": twist_cap,
        "com_offset_cm": np.linalg.norm(off, axis=1) * 100,
        "margin": np.where(seal_ok, margin, 0.0),
        "soft_cap_n": np.full(M, params.soft_vacuum_hold_n),
        "body": np.where(code == R.S_COLLIDE, obs_body, -1).astype(np.float64),
    }
    return code, metrics
