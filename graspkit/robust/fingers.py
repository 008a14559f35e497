"""Two fingers under pose error: clear the observed points, touch in the closing region, stay in the cone.

References
----------
ten Pas and Platt (antipodal hands on point clouds); Mahler et al., "Dex-Net 2.0".
"""

from __future__ import annotations

from typing import Iterator

import numpy as np

from ..collision import (ObstacleIndex, SweepParams, Walls, candidate_pairs, frame_coordinates, local_pairs,
                         swept_collisions, tool_part_codes)
from ..grippers import GripperSpec
from ..cloud.normals import smallest_eigvecs
from .params import RobustParams

__all__ = ["parallel_success", "perturbed_poses"]


def _grow(g: GripperSpec, dp: np.ndarray, dR: np.ndarray, sweep: SweepParams, half_w: np.ndarray
          ) -> tuple[float, float, float]:
    """Bounds on how far a tool point moves under the drawn perturbations.

    Returns the largest displacement of any tool point (m), the largest translation (m) and the
    largest rotation's chord factor: a tool point at distance ``r`` from the tool centre point moves
    at most ``t + c r``, so one that reaches a point at distance ``s`` was within
    ``(t + c s) / (1 - c)`` of it."""
    ang = np.arccos(np.clip((np.trace(dR, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0))
    chord = float(np.max(2 * np.sin(ang / 2), initial=0.0))
    t = float(np.max(np.linalg.norm(dp, axis=1), initial=0.0))
    lever = np.hypot(g.body_length + sweep.approach_distance,
                     max(float(half_w.max(initial=0.0)) + g.finger_thickness, g.palm_width / 2, g.wrist_radius,
                         g.cup_radius))
    return t + chord * lever, t, chord


def _pair_grow(q: np.ndarray, t: float, chord: float) -> np.ndarray:
    """(n,) room each pair's point needs: the displacement bound of a tool point near it."""
    return (t + chord * np.linalg.norm(q, axis=1)) / max(1.0 - chord, 1e-6) + 1e-4


def _smallest_eigvec2(c: np.ndarray) -> np.ndarray:
    """Unit eigenvector of the smallest eigenvalue of each symmetric 2 x 2 matrix ``(n, 2, 2)``."""
    a, b, d = c[:, 0, 0], c[:, 0, 1], c[:, 1, 1]
    lam = 0.5 * (a + d) - np.hypot(0.5 * (a - d), b)
    u = np.stack([b, lam - a], -1)  # both rows of (A - lam I) rotated; take the longer
    w = np.stack([lam - d, b], -1)
    nu, nw = np.einsum("ij,ij->i", u, u), np.einsum("ij,ij->i", w, w)
    v = np.where((nu >= nw)[:, None], u, w)
    nv = np.sqrt(np.maximum(nu, nw))
    with np.errstate(invalid="ignore", divide="ignore"):
        v = v / nv[:, None]
    return np.where((nv > 0)[:, None] & np.isfinite(v), v, np.array([1.0, 0.0]))


def _patch_normals(n_idx: np.ndarray, loc: np.ndarray, sel: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Contact-patch normals ``(size, 3)`` (tool frame) and point counts from per-entry moments.

    A patch seen face-on from the approach (its normal within 45 deg of z) is an edge of the visible
    surface: the contact is on the unseen side below it, taken as extruded along the approach, and
    its normal is the in-plane normal of the edge."""
    idx, v = n_idx[sel], loc[sel]
    cnt = np.bincount(idx, minlength=size).astype(np.float64)
    mean = np.stack([np.bincount(idx, v[:, i], size) for i in range(3)], -1) / np.maximum(cnt, 1)[:, None]
    d = v - mean[idx]
    cov = np.stack([np.bincount(idx, d[:, i] * d[:, j], size) for i in range(3) for j in range(3)], -1)
    cov = cov.reshape(size, 3, 3) / np.maximum(cnt, 1)[:, None, None]
    n3 = smallest_eigvecs(cov + 1e-12 * np.eye(3))
    c2 = cov[:, :2, :2]
    n2 = np.concatenate([_smallest_eigvec2(c2), np.zeros((size, 1))], axis=1)
    face_on = np.abs(n3[:, 2]) > np.cos(np.pi / 4)
    n = np.where(face_on[:, None], n2, n3)
    return np.where((cnt >= 3)[:, None], n, np.array([1.0, 0.0, 0.0])), cnt


_CHUNK = 2048  # pairs per (pairs x K) block: the (2048, 3 K) float64 table stays in the cache


def _perturbed_local(q: np.ndarray, pi: np.ndarray, b: np.ndarray, dR: np.ndarray
                     ) -> Iterator[tuple[slice, np.ndarray, np.ndarray, np.ndarray]]:
    """Blocks of the pairs' points in every perturbed tool frame: ``(rows, x, y, z)``, each ``(n, K)``.

    The point ``q`` of a pair (nominal tool frame) is at ``(q - b_k) dR_k`` in the frame of the
    ``k``-th perturbed pose: one matrix product ``q A - C`` with ``A`` the K rotations side by side.
    ``pi`` is sorted, and a block holds whole grasps (it ends where a grasp's rows start)."""
    K, n = len(dR), len(q)
    A = dR.transpose(1, 2, 0).reshape(3, 3 * K)  # A[j, i K + k] = dR[k, j, i]
    C = np.einsum("kmj,kji->mik", b, dR).reshape(b.shape[1], 3 * K)
    edges = np.unique(np.r_[0, np.searchsorted(pi, pi[np.arange(_CHUNK, n, _CHUNK)]), n])
    for a, e in zip(edges[:-1], edges[1:]):
        rows = slice(int(a), int(e))
        L = q[rows] @ A
        L -= C[pi[rows]]
        yield rows, L[:, :K], L[:, K:2 * K], L[:, 2 * K:]


def _band_pairs(poses: np.ndarray, half_w: np.ndarray, g: GripperSpec, index: ObstacleIndex, depth: float,
                grow: float) -> tuple[np.ndarray, np.ndarray]:
    """(pose, point) pairs within ``grow`` of the closing region's box (``|x| < w/2``, ``|y| <=
    finger_depth/2``, ``-depth <= z <= 0``): pose indices ``(n,)`` and tool-frame points ``(n, 3)``.

    Cells are tested first against the box grown by their half diagonal."""
    if not len(index) or not len(poses):
        return np.zeros(0, np.intp), np.zeros((0, 3))
    fd2 = g.finger_depth / 2
    pis, qs = [], []
    for a in range(0, len(poses), 64):
        blk = slice(a, min(a + 64, len(poses)))
        x, y, z = frame_coordinates(poses[blk], index.centres)
        gc = grow + index.half_diagonal
        bi, ci = np.nonzero((np.abs(x) < half_w[blk, None] + gc) & (np.abs(y) <= fd2 + gc) & (z <= gc)
                            & (z >= -depth - gc))
        pi, qi = index.expand(bi + a, ci)
        px, py, pz = local_pairs(poses, pi, index.points[qi])
        keep = (np.abs(px) < half_w[pi] + grow) & (np.abs(py) <= fd2 + grow) & (pz <= grow) & (pz >= -depth - grow)
        pis.append(pi[keep])
        qs.append(np.stack([px[keep], py[keep], pz[keep]], axis=-1))
    return np.concatenate(pis), np.concatenate(qs)


def _clear(poses: np.ndarray, half_w: np.ndarray, index: ObstacleIndex, g: GripperSpec, b: np.ndarray,
           dR: np.ndarray, sweep: SweepParams, grow: float, t_max: float, chord: float, clear: np.ndarray) -> None:
    """Clear ``clear[m K + k]`` where the ``k``-th perturbed swept tool of grasp ``m`` meets a point.

    The candidates come from the tool grown by each point's own displacement bound; the K poses are
    then tested on the same candidates.  Pairs in front of the palm can only meet a finger: they get
    the finger box alone."""
    K = len(dR)
    c = max(1.0 - chord, 1e-6)
    pi, _, *xyz = candidate_pairs(poses, half_w, g, index, sweep, grow=grow, return_local=True,
                                  room=(t_max / c + 1e-4, chord / c))
    if not len(pi):
        return
    q = np.stack(xyz, axis=-1)
    hw = half_w[pi]
    m, head = sweep.margin, g.head_length
    fingers_only = (not g.is_suction) & (q[:, 2] - _pair_grow(q, t_max, chord) > -head + m)
    x_in, y_out = hw[:, None], g.finger_depth / 2 + m
    x_out = x_in + g.finger_thickness + m
    z_top, z_bot = m - sweep.tip_tolerance, -head - sweep.approach_distance - m
    hits = []
    for rows, x, y, z in _perturbed_local(q, pi, b, dR):
        ax = np.abs(x)
        h = (ax >= x_in[rows]) & (ax <= x_out[rows]) & (np.abs(y) <= y_out) & (z <= z_top) & (z >= z_bot)
        rest = ~fingers_only[rows]
        if rest.any():
            h[rest] = tool_part_codes(x[rest], y[rest], z[rest], hw[rows][rest, None], g, sweep, 0.0) > 0
        r, k = np.nonzero(h)
        hits.append(pi[rows][r] * K + k)
    clear[np.concatenate(hits)] = False


def parallel_success(poses: np.ndarray, half_w: np.ndarray, item: ObstacleIndex, obstacles: ObstacleIndex | None,
                      g: GripperSpec, dp: np.ndarray, dR: np.ndarray, p: RobustParams, sweep: SweepParams,
                      walls: Walls | None) -> dict[str, np.ndarray]:
    """Per-pose success ``(M, K)`` of two-finger grasps and its factors."""
    M, K = len(poses), len(dp)
    grow, t_max, chord = _grow(g, dp, dR, sweep, half_w)
    b = np.einsum("mji,kj->kmi", poses[:, :3, :3], dp)  # (K, M, 3): each translation error in each nominal frame
    clear = np.ones(M * K, dtype=bool)
    for index in (item, obstacles):
        if index is not None:
            _clear(poses, half_w, index, g, b, dR, sweep, grow, t_max, chord, clear)
    if walls is not None:
        pert = perturbed_poses(poses, dp, dR)
        clear &= ~swept_collisions(pert, g, None, widths=np.repeat(2 * half_w, K), walls=walls, params=sweep).hit
    # contacts in the closing region: a point there at some pose is within t + chord r_c of the region,
    # r_c the distance of the region's farthest corner from the tool centre point
    depth = min(p.contact_depth, g.finger_length)
    r_c = float(np.sqrt(float(half_w.max(initial=0.0)) ** 2 + (g.finger_depth / 2) ** 2 + depth ** 2))
    g_c = min(grow, t_max + chord * r_c + 1e-4)
    pi, q0 = _band_pairs(poses, half_w, g, item, depth, g_c)
    room = np.minimum(_pair_grow(q0, t_max, chord), g_c)
    near = ((np.abs(q0[:, 0]) < half_w[pi] + room) & (np.abs(q0[:, 1]) <= g.finger_depth / 2 + room)
            & (q0[:, 2] <= room) & (q0[:, 2] >= -depth - room))  # only the points that may be in the contact band
    pi, q0 = pi[near], q0[near]
    hw = half_w[pi]
    fd2 = g.finger_depth / 2

    # one pass over blocks of whole grasps: per (grasp, pose) the count and the x extent of the points
    # in the closing region, then the entries of its two contact patches (within pad_depth of the extremes)
    n_in = np.zeros((M, K), dtype=np.intp)
    xmin = np.full((M, K), np.inf)
    xmax = np.full((M, K), -np.inf)
    picks = []
    for rows, x, y, z in _perturbed_local(q0, pi, b, dR):
        inreg = (np.abs(x) < hw[rows, None]) & (np.abs(y) <= fd2) & (z <= 0) & (z >= -depth)
        pr = pi[rows]
        st = np.flatnonzero(np.r_[True, pr[1:] != pr[:-1]])
        run = np.diff(np.r_[st, len(pr)])
        n_in[pr[st]] = np.add.reduceat(inreg.astype(np.intp), st, axis=0)
        lo_x = np.minimum.reduceat(np.where(inreg, x, np.inf), st, axis=0)
        hi_x = np.maximum.reduceat(np.where(inreg, x, -np.inf), st, axis=0)
        xmin[pr[st]], xmax[pr[st]] = lo_x, hi_x
        lft = inreg & (x <= np.repeat(lo_x + p.pad_depth, run, axis=0))
        rgt = inreg & (x >= np.repeat(hi_x - p.pad_depth, run, axis=0))
        r, k = np.nonzero(lft | rgt)
        picks.append(np.stack([r + rows.start, k, lft[r, k], rgt[r, k]]))
    r, kk, lf, rf = np.concatenate(picks, axis=1) if picks else np.zeros((4, 0), np.intp)
    o = np.lexsort((r, kk))  # perturbation-major, then pair order
    r, kk, lf, rf = r[o], kk[o], lf[o].astype(bool), rf[o].astype(bool)
    fi = pi[r] * K + kk
    lo = np.einsum("nj,nji->ni", q0[r] - b[kk, pi[r]], dR[kk])
    n_in, xmin, xmax = n_in.reshape(-1), xmin.reshape(-1), xmax.reshape(-1)
    nl, cl = _patch_normals(fi, lo, lf, M * K)
    nr, cr = _patch_normals(fi, lo, rf, M * K)
    cos_cone = np.cos(np.arctan(p.finger_friction))
    width = xmax - xmin
    grip = ((n_in >= p.min_contact_points) & (cl >= 1) & (cr >= 1) & (width >= g.min_opening)
            & (np.abs(nl[:, 0]) >= cos_cone) & (np.abs(nr[:, 0]) >= cos_cone))
    success = (clear & grip).astype(np.float64).reshape(M, K)
    ang = np.degrees(np.arccos(np.clip(np.minimum(np.abs(nl[:, 0]), np.abs(nr[:, 0])), 0.0, 1.0)))
    return {"success": success, "clear": clear.reshape(M, K).astype(np.float64),
            "contact_angle_deg": ang.reshape(M, K), "width": np.where(np.isfinite(width), width, np.nan).reshape(M, K)}


def perturbed_poses(poses: np.ndarray, dp: np.ndarray, dR: np.ndarray) -> np.ndarray:
    """(M*K, 4, 4): each pose under each perturbation (grasp-major)."""
    M, K = len(poses), len(dp)
    out = np.repeat(poses, K, axis=0)
    out[:, :3, :3] = np.einsum("mij,kjl->mkil", poses[:, :3, :3], dR).reshape(M * K, 3, 3)
    out[:, :3, 3] = (poses[:, None, :3, 3] + dp[None]).reshape(M * K, 3)
    return out


