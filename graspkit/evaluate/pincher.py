"""Parallel-finger outcome model, batched over poses: approach, closing, friction hold.

1. **Approach.**  Each finger is a box (thickness along tool x, depth along tool y, length along
   tool z behind the tip).  It moves along the approach from ``approach_distance`` back to the pose.
   Rays from a grid on each fingertip's cross-section, cast along the approach over that whole path,
   sweep the finger's volume; so do rays from the palm's face, which sits ``finger_length`` behind
   the tips.  Any hit before the end of the path, on the item, the tote, the floor or another item,
   is a collision.
2. **Closing.**  Rays from a grid on each open finger's inner face, cast along the closing
   direction, find where each finger first meets material.  Both fingers must meet the item, and
   neither may meet another body first.  The cells within ``pad_compliance`` of a finger's first
   contact form its contact patch: an area, a centroid and a mean normal.
3. **Antipodal test.**  Each finger pushes along the closing line; the patch normal must lie inside
   the friction cone (half angle ``atan(finger_friction)``).
4. **Hold.**  Friction of both patches (``2 * mu * F_grip``) must carry the weight's component across
   the grip axis.  The torque of the weight about the grip axis (the centre of mass offset) must stay
   below the patches' torsional friction, ``mu * F_grip * 2/3 * (r_left + r_right)`` for discs of the
   patch areas.

Deformable items (``ItemProps.deformable``) follow the thesis's CNA + Pincher practice on cloth,
gloves and balloons.  The fingers press into the soft item instead of colliding with it.  The pinch
succeeds when the fingertips reach the material (within ``soft_reach`` above its surface, or inside
it), the tote and the other items stay clear, no finger lands on a label, and the weight is within
what a pinched fold holds (``soft_hold_n``).  Flimsy items (thin slippery cloth) need the tips at
least ``flimsy_depth`` into the material.

References
----------
Thesis sections 3.2.1 (Table 3.1), 4.1.1, 5.2 (CNA with the Pincher on deformables) and 5.3.
"""

from __future__ import annotations

import numpy as np

from ..grippers import GripperSpec
from . import reasons as R
from .params import OutcomeParams
from .world import ITEM, OTHER, SUPPORT, World


__all__ = ["evaluate_parallel", "finger_samples"]


def finger_samples(gripper: GripperSpec, params: OutcomeParams) -> dict[str, np.ndarray]:
    """Sample layout of the hand in the tool frame (metres).

    Returns
    -------
    dict with
        ``tips`` (2, T, 2): x, y of the fingertip cross-section grid, left (x < 0) then right;
        ``palm`` (P, 2): x, y of the palm face grid;
        ``gap`` (G, 2): x, y between the fingertips;
        ``close_y`` (Ny,), ``close_z`` (Nz,): inner-face grid (z <= 0 behind the tips);
        ``close_area`` (Ny, Nz): area each inner-face ray stands for (m^2).
    """
    w, th, dep = gripper.max_opening, gripper.finger_thickness, gripper.finger_depth
    nx, ny = params.finger_grid
    xs = w / 2 + th * np.linspace(0.0, 1.0, nx)
    ys = dep * np.linspace(-0.5, 0.5, ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    right = np.stack([gx.ravel(), gy.ravel()], axis=-1)
    left = right * np.array([-1.0, 1.0])
    outer = w / 2 + th
    px, py = np.meshgrid(np.linspace(-outer, outer, max(3, int(np.ceil(2 * outer / 0.01)) + 1)), ys, indexing="ij")
    gapx, gapy = np.meshgrid(np.linspace(-w / 2, w / 2, 3) * 0.9, ys[[0, ny // 2, -1]], indexing="ij")
    nyc, nzc = params.close_grid
    zmax = min(gripper.finger_length, params.close_depth_max)
    edges = zmax * (np.arange(nzc + 1) / nzc) ** 2  # dense near the tip, where thin items sit
    close_z = -0.5 * (edges[:-1] + edges[1:])
    close_y = dep * (np.arange(nyc) + 0.5) / nyc - dep / 2
    area = (dep / nyc) * np.diff(edges)[None, :].repeat(nyc, axis=0)
    return {
        "tips": np.stack([left, right]),
        "palm": np.stack([px.ravel(), py.ravel()], axis=-1),
        "gap": np.stack([gapx.ravel(), gapy.ravel()], axis=-1),
        "close_y": close_y,
        "close_z": close_z,
        "close_area": area,
    }


def _through_item(world: World, origins: np.ndarray, dirs: np.ndarray, dist: np.ndarray, body: np.ndarray,
                  max_iter: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """First hit of a non-item body along the rays, seeing through the (soft) item."""
    dist = dist.copy()
    body = body.copy()
    for _ in range(max_iter):
        redo = np.flatnonzero(body.ravel() == ITEM)
        if not redo.size:
            break
        o = origins.reshape(-1, 3)[redo]
        d = dirs.reshape(-1, 3)[redo]
        t0 = dist.ravel()[redo] + 1e-5
        t, b, _ = world.cast(o + t0[:, None] * d, d, normals=False)
        flat_d, flat_b = dist.reshape(-1), body.reshape(-1)
        flat_d[redo] = t0 + t
        flat_b[redo] = b
    return dist, body


def evaluate_parallel(world: World, poses: np.ndarray, gripper: GripperSpec, params: OutcomeParams
                      ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Outcome codes and numbers of two-finger grasps.

    Parameters
    ----------
    world : World
        Item, support and other items.
    poses : (M, 4, 4) float
        Tool poses (z = approach, x = closing, origin = midpoint between the fingertips), world.
    gripper : GripperSpec
        A parallel gripper (``max_opening``, ``finger_*``).  The hand is fully open on the approach.
    params : OutcomeParams
        Model constants.

    Returns
    -------
    code : (M,) int
        Detail codes of :mod:`graspkit.evaluate.reasons` (0 = lifted).
    metrics : dict of str to (M,) float
        ``width_m`` (closed width), ``contact_angle_deg``, ``cone_deg``, ``load_n``, ``grip_cap_n``,
        ``torque_nm``, ``torque_cap_nm``, ``gap_mm`` (soft items), ``margin`` (>= 1 holds), ``body``.
    """
    M = len(poses)
    smp = finger_samples(gripper, params)
    X, Y, Z, p = poses[:, :3, 0], poses[:, :3, 1], poses[:, :3, 2], poses[:, :3, 3]
    L, D, w = gripper.finger_length, params.approach_distance, gripper.max_opening
    soft = world.props.deformable

    def along(xy: np.ndarray, z: float) -> np.ndarray:
        return (p[:, None] + xy[None, :, 0, None] * X[:, None] + xy[None, :, 1, None] * Y[:, None]
                + z * Z[:, None])

    # 1. approach sweep: fingertips and gap over L + D, palm over D
    tips = smp["tips"].reshape(-1, 2)
    n_tip, n_gap = len(tips), len(smp["gap"])
    sweep_xy = np.concatenate([tips, smp["gap"], smp["palm"]])
    o_sweep = along(sweep_xy, -(L + D))
    d_sweep = np.broadcast_to(Z[:, None], o_sweep.shape)
    # 2. closing rays from the inner faces
    cy, cz = np.meshgrid(smp["close_y"], smp["close_z"], indexing="ij")  # (Ny, Nz)
    ny, nz = cy.shape
    face = np.stack([np.full(cy.size, -w / 2), cy.ravel(), cz.ravel()], axis=-1)
    face = np.concatenate([face, face * np.array([-1.0, 1.0, 1.0])])  # left then right
    o_close = (p[:, None] + face[None, :, 0, None] * X[:, None] + face[None, :, 1, None] * Y[:, None]
               + face[None, :, 2, None] * Z[:, None])
    sign = np.concatenate([np.ones(cy.size), -np.ones(cy.size)])
    d_close = sign[None, :, None] * X[:, None]

    origins = np.concatenate([o_sweep, o_close], axis=1)
    dirs = np.concatenate([d_sweep, d_close], axis=1)
    dist, body, normal = world.cast(origins, dirs)
    ns = sweep_xy.shape[0]
    s_dist, s_body = dist[:, :ns], body[:, :ns]
    c_dist = dist[:, ns:].reshape(M, 2, ny * nz)
    c_body = body[:, ns:].reshape(M, 2, ny * nz)
    c_norm = normal[:, ns:].reshape(M, 2, ny * nz, 3)
    tol = params.contact_tol

    if soft:  # the fingers press into a soft item: see through it for the tote and the neighbours
        s_dist_o, s_body_o = _through_item(world, o_sweep, d_sweep, s_dist, s_body)
    else:
        s_dist_o, s_body_o = s_dist, s_body
    tip_len = np.concatenate([np.full(n_tip + n_gap, L + D), np.full(len(smp["palm"]), D)])
    hit_before = s_dist_o < tip_len[None] - tol
    is_palm = np.zeros(ns, dtype=bool)
    is_palm[n_tip + n_gap:] = True
    is_gap = np.zeros(ns, dtype=bool)
    is_gap[n_tip:n_tip + n_gap] = True
    finger_item = (hit_before & (s_body_o == ITEM) & ~is_palm & ~is_gap).any(axis=1)
    obs = (s_body_o == SUPPORT) | (s_body_o == OTHER)
    finger_obs_mask = hit_before & obs & ~is_palm & ~is_gap
    palm_mask = hit_before & is_palm & (obs | ((s_body_o == ITEM) & (not soft)))
    # the floor (z = 0 in the scene contract) analytically too: a soft item resting on it shares its
    # faces with the floor, where ray casting cannot tell which surface comes first
    corners = along(tips, 0.0)
    below = (corners[..., 2] < world.floor_z - tol).any(axis=1)
    finger_obs = finger_obs_mask.any(axis=1) | below
    palm_hit = palm_mask.any(axis=1)

    def first_body(mask: np.ndarray) -> np.ndarray:
        d = np.where(mask, s_dist_o, np.inf)
        return s_body_o[np.arange(M), d.argmin(axis=1)]

    body_report = np.where(finger_obs_mask.any(axis=1), first_body(finger_obs_mask),
                           np.where(below, SUPPORT, np.where(palm_hit, first_body(palm_mask), -1)))

    # closing contacts
    in_open = c_dist <= w
    item_c = (c_body == ITEM) & in_open
    obs_c = ((c_body == SUPPORT) | (c_body == OTHER)) & in_open
    t_item = np.where(item_c, c_dist, np.inf).min(axis=2)  # (M, 2)
    t_obs_all = np.where(obs_c, c_dist, np.inf)
    t_obs = t_obs_all.min(axis=2)
    blocked_side = np.isfinite(t_obs) & (t_obs <= t_item + params.pad_compliance)
    blocked = blocked_side.any(axis=1)
    b_obs = c_body.reshape(M, -1)[np.arange(M), t_obs_all.reshape(M, -1).argmin(axis=1)]
    body_report = np.where((body_report < 0) & blocked, b_obs, body_report)
    empty = ~np.isfinite(t_item).all(axis=1)
    width = w - np.where(np.isfinite(t_item), t_item, 0.0).sum(axis=1)
    patch = item_c & (c_dist <= t_item[..., None] + params.pad_compliance)
    area_w = np.tile(smp["close_area"].ravel(), 2).reshape(2, -1)[None] * patch
    A = area_w.sum(axis=2)  # (M, 2)
    hits = origins[:, ns:].reshape(M, 2, -1, 3) + np.where(np.isfinite(c_dist), c_dist, 0.0)[..., None] * \
        dirs[:, ns:].reshape(M, 2, -1, 3)
    cen = np.einsum("msk,mskd->msd", area_w, hits) / np.maximum(A, 1e-12)[..., None]
    nrm = np.einsum("msk,mskd->msd", area_w, c_norm)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=2, keepdims=True), 1e-12)
    push = np.stack([X, -X], axis=1)  # each finger's force direction on the item
    cosang = np.clip(-np.einsum("msd,msd->ms", nrm, push), -1.0, 1.0)
    angle = np.degrees(np.arccos(cosang)).max(axis=1)
    cone = np.degrees(np.arctan(params.finger_friction))
    if world.props.has_label:
        lab_frac = (area_w * world.in_label(hits)).sum(axis=2) / np.maximum(A, 1e-12)
        on_label = (lab_frac > 0.5).any(axis=1)
    else:
        on_label = np.zeros(M, dtype=bool)

    g_eff = params.gravity + params.lift_accel
    f_g = np.array([0.0, 0.0, -world.mass * g_eff])
    e = cen[:, 1] - cen[:, 0]
    en = np.linalg.norm(e, axis=1, keepdims=True)
    e = np.where(en > 1e-6, e / np.maximum(en, 1e-12), X)
    load = np.linalg.norm(f_g[None] - (e @ f_g)[:, None] * e, axis=1)
    grip_cap = 2 * params.finger_friction * params.grip_force_n
    mid = 0.5 * (cen[:, 0] + cen[:, 1])
    torque = np.abs(np.einsum("md,md->m", np.cross(world.com[None] - mid, f_g[None]), e))
    r_patch = np.sqrt(A / np.pi)
    torque_cap = params.finger_friction * params.grip_force_n * (2.0 / 3.0) * r_patch.sum(axis=1)

    code = np.zeros(M, dtype=np.int64)
    if soft:
        tip_item = (s_body[:, :n_tip + n_gap] == ITEM)
        s_surf = np.where(tip_item, s_dist[:, :n_tip + n_gap] - (L + D), np.inf).min(axis=1)
        tip_pts = o_sweep[:, :n_tip + n_gap] + np.where(np.isfinite(s_dist[:, :n_tip + n_gap]),
                                                       s_dist[:, :n_tip + n_gap], 0.0)[..., None] * Z[:, None]
        if world.props.has_label:
            lab = world.in_label(tip_pts) & tip_item
            on_label = lab.sum(axis=1) > 0.5 * np.maximum(tip_item.sum(axis=1), 1)
        soft_load = world.mass * g_eff
        checks = [
            (finger_obs, R.P_COLLIDE),
            (palm_hit, R.P_PALM),
            (~np.isfinite(s_surf), R.P_SOFT_MISS),
            (s_surf > params.soft_reach, R.P_SOFT_SHORT),
            (on_label, R.P_LABEL),
            (np.full(M, soft_load > params.soft_hold_n), R.P_SOFT_HEAVY),
            (np.full(M, world.props.flimsy) & (s_surf > -params.flimsy_depth), R.P_FLIMSY),
        ]
        margin = np.full(M, params.soft_hold_n / max(soft_load, 1e-12))
        load_m = np.full(M, soft_load)
        gap = np.where(np.isfinite(s_surf), s_surf * 1e3, np.nan)
    else:
        checks = [
            (finger_item, R.P_COLLIDE_ITEM),
            (finger_obs, R.P_COLLIDE),
            (palm_hit, R.P_PALM),
            (blocked, R.P_BLOCKED),
            (empty, R.P_EMPTY),
            ((width >= 0) & (width < gripper.min_opening), R.P_THIN),
            (on_label, R.P_LABEL),
            ((angle > cone) | (width < 0), R.P_ANTIPODAL),  # width < 0: contacts cross (a slanted item)
            (load > grip_cap, R.P_SLIP),
            (torque > torque_cap, R.P_ROTATE),
        ]
        with np.errstate(divide="ignore", invalid="ignore"):
            margin = np.minimum(np.where(load > 0, grip_cap / np.maximum(load, 1e-12), np.inf),
                                np.where(torque > 0, torque_cap / np.maximum(torque, 1e-12), np.inf))
        load_m = load
        gap = np.full(M, np.nan)
    for failed, c_ in reversed(checks):
        code = np.where(failed, c_, code)
    held = np.isin(code, (0, R.P_SLIP, R.P_ROTATE, R.P_SOFT_HEAVY, R.P_FLIMSY))
    metrics = {
        "opening_cm": np.full(M, w * 100),
        "width_m": np.where(empty, np.nan, width),
        "contact_angle_deg": np.where(empty, np.nan, angle),
        "cone_deg": np.full(M, cone),
        "load_n": load_m,
        "grip_cap_n": np.full(M, grip_cap),
        "soft_cap_n": np.full(M, params.soft_hold_n),
        "torque_nm": torque,
        "torque_cap_nm": torque_cap,
        "gap_mm": gap,
        "need_mm": np.full(M, params.flimsy_depth * 1e3),
        "margin": np.where(held, margin, 0.0),
        "body": body_report.astype(np.float64),
    }
    return code, metrics
