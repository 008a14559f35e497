"""Hand candidates: collision-free two-finger hands around each local frame.

For every sample ``p`` with frame ``(n, a, b)`` (normal, curvature axis, binormal), hands are
placed at ``num_orientations`` angles ``theta`` about the axis: approach
``z = -cos(theta) n + sin(theta) b`` (into the surface), closing ``x = cos(theta) b + sin(theta) n``
and ``y = a``, so that the closing plane (orthogonal to ``a``, Eq. 3.6) contains ``p`` and is
parallel to the cutting plane.  For each orientation the fingers are slid along ``x``
(``num_placements`` offsets keeping ``p`` between them) and the hand is pushed forward along ``z``
from an initial 1 cm bite until just before it would touch the cloud, as gpd does.

Everything is batched over samples x orientations x placements x depths:

1. one radius search gives every (sample, point) pair within reach of the hand;
2. the pair offsets (and the point normals) are expressed in all hand frames at once (three
   dot products and a rotation in the (b, n) plane), and the points inside the hand's slab
   ``|y| <= height / 2`` are binned into grids over the closing plane ``(x, z)`` with
   ``bincount``: occupancy and friction-cone hits on either finger side
   (:func:`graspkit.agile.antipodal.cone_hits`);
3. summed-area tables of the occupancy give the number of points inside both fingers, the
   base and the closing region for every placement and depth by four look-ups each.

A hand is kept when it is collision-free at the initial bite (and is deepened while it stays
so) and its closing region holds at least ``min_closing_points`` points.  Among the placements
of one orientation, the one enclosing the most points wins (ties: the most central).  Each
kept hand carries the grid cells of its closing region (the raw grasp image) and its
friction-cone counts.

References
----------
Thesis section 3.1.2, Eq. 3.6 and Fig. 3.5 (hand geometry, closing region, cutting plane);
ten Pas and Platt, ISRR 2015 (hand search); gpd's finger placement and hand deepening.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InvalidParameterError
from ..grippers import GripperSpec
from .frames import LocalFrames
from .antipodal import cone_hits
from .params import AntipodalParams, CandidateParams

__all__ = ["HandGeometry", "Hands", "hand_geometry", "generate_hands", "hand_orientations", "CLOSING_CHANNELS"]

#: Channels of :attr:`Hands.closing`: points, and points whose normal lies in the friction cone
#: of the -x resp. +x finger side.
CLOSING_CHANNELS = ("count", "cone_minus_x", "cone_plus_x")


@dataclass(frozen=True)
class HandGeometry:
    """The hand as the search sees it (m).

    Attributes
    ----------
    opening : float
        Inside distance between the fingers (the gripper's ``max_opening``).
    finger_thickness : float
        Finger extent along the closing direction.
    length : float
        Collision-checked finger length along the approach.
    height : float
        Extent of fingers and base along the curvature axis.
    base_depth : float
        Thickness of the base behind the fingers.
    """

    opening: float
    finger_thickness: float
    length: float
    height: float
    base_depth: float

    @property
    def reach(self) -> float:
        """Half-width of the region the fingers can occupy along the closing direction (m)."""
        return self.opening + self.finger_thickness


def hand_geometry(gripper: GripperSpec, params: CandidateParams | None = None) -> HandGeometry:
    """The search geometry of a parallel gripper.

    Raises
    ------
    InvalidParameterError
        For a suction gripper or a zero opening.
    """
    p = params or CandidateParams()
    if gripper.kind != "parallel":
        raise InvalidParameterError(f"AGILE plans two-finger hands; gripper {gripper.name!r} is {gripper.kind!r}")
    if gripper.max_opening <= 0 or gripper.finger_length <= 0:
        raise InvalidParameterError(
            f"gripper {gripper.name!r} needs max_opening > 0 and finger_length > 0 m, got "
            f"{gripper.max_opening} and {gripper.finger_length}")
    height = p.hand_height if p.hand_height is not None else (gripper.finger_depth or 0.02)
    return HandGeometry(
        opening=float(gripper.max_opening), finger_thickness=float(max(gripper.finger_thickness, 1e-3)),
        length=float(min(gripper.finger_length, p.max_collision_length)), height=float(height),
        base_depth=float(p.base_depth),
    )


@dataclass
class Hands:
    """``M`` hand candidates with the content of their closing regions.

    Attributes
    ----------
    poses : (M, 4, 4) float
        ``tool2cloud``: x = closing, y = curvature axis, z = approach, origin = midpoint between
        the fingertips.
    sample : (M,) int
        Index of the hand's sample in the :class:`LocalFrames`.
    orientation : (M,) int
        Index of the orientation about the axis.
    offset : (M,) float
        Placement of the hand centre along the closing direction relative to the sample (m).
    depth : (M,) float
        Fingertip depth beyond the sample along the approach (m).
    widths : (M,) float
        Extent of the enclosed points along the closing direction (m).
    counts : (M,) int
        Points in the closing region.
    cone_counts : (M, 2) int
        Closing-region points whose normal lies in the friction cone of the ``-x`` / ``+x``
        finger side.
    closing : (M, 3, R, W) float32
        The closing region on the grid: ``R`` rows from the fingertips back along the approach,
        ``W`` columns across the closing direction; channels :data:`CLOSING_CHANNELS` (sums
        per cell).
    geometry : HandGeometry
    """

    poses: np.ndarray
    sample: np.ndarray
    orientation: np.ndarray
    offset: np.ndarray
    depth: np.ndarray
    widths: np.ndarray
    counts: np.ndarray
    cone_counts: np.ndarray
    closing: np.ndarray
    geometry: HandGeometry

    def __len__(self) -> int:
        return len(self.poses)

    @property
    def positions(self) -> np.ndarray:
        """(M, 3) fingertip midpoints (m)."""
        return self.poses[:, :3, 3]

    @property
    def approaches(self) -> np.ndarray:
        """(M, 3) approach directions."""
        return self.poses[:, :3, 2]

    @property
    def axes(self) -> np.ndarray:
        """(M, 3) curvature axes (tool y)."""
        return self.poses[:, :3, 1]

    @property
    def closings(self) -> np.ndarray:
        """(M, 3) closing directions."""
        return self.poses[:, :3, 0]

    def take(self, index: np.ndarray) -> "Hands":
        """Subset of hands by index or mask."""
        i = np.arange(len(self))[index]
        return Hands(self.poses[i], self.sample[i], self.orientation[i], self.offset[i], self.depth[i],
                     self.widths[i], self.counts[i], self.cone_counts[i], self.closing[i], self.geometry)

    @classmethod
    def concat(cls, a: "Hands", b: "Hands", sample_offset: int = 0) -> "Hands":
        """The hands of ``a`` followed by those of ``b``, whose ``sample`` indices shift by ``sample_offset``."""
        if not len(b):
            return a
        if not len(a):
            a = cls.empty(b.geometry, *b.closing.shape[2:])
        return cls(np.concatenate([a.poses, b.poses]), np.concatenate([a.sample, b.sample + sample_offset]),
                   np.concatenate([a.orientation, b.orientation]), np.concatenate([a.offset, b.offset]),
                   np.concatenate([a.depth, b.depth]), np.concatenate([a.widths, b.widths]),
                   np.concatenate([a.counts, b.counts]), np.concatenate([a.cone_counts, b.cone_counts]),
                   np.concatenate([a.closing, b.closing]), a.geometry)

    @classmethod
    def empty(cls, geometry: HandGeometry, rows: int = 1, cols: int = 1) -> "Hands":
        z = np.zeros(0)
        zi = np.zeros(0, dtype=np.int64)
        return cls(np.zeros((0, 4, 4)), zi, zi, z, z, z, zi, np.zeros((0, 2), dtype=np.int64),
                   np.zeros((0, len(CLOSING_CHANNELS), rows, cols), dtype=np.float32), geometry)


def hand_orientations(num_orientations: int) -> np.ndarray:
    """Angles about the curvature axis (rad), evenly spread over [-pi/2, pi/2)."""
    return np.linspace(-np.pi / 2, np.pi / 2, int(num_orientations), endpoint=False)


def _rect(integral: np.ndarray, x0: np.ndarray, x1: np.ndarray, z0: np.ndarray, z1: np.ndarray) -> np.ndarray:
    """Sums of cells ``[x0, x1) x [z0, z1)`` of grids given by their summed-area tables.

    ``integral`` is (G, Bx + 1, Bz + 1); ``x0, x1`` (P,) and ``z0, z1`` (P, D) bin bounds.
    Returns (G, P, D).
    """
    xa, xb = x0[:, None], x1[:, None]
    return (integral[:, xb, z1] - integral[:, xa, z1] - integral[:, xb, z0] + integral[:, xa, z0])


def generate_hands(
    points: np.ndarray,
    frames: LocalFrames,
    gripper: GripperSpec,
    params: CandidateParams | None = None,
    *,
    normals: np.ndarray | None = None,
    antipodal: AntipodalParams | None = None,
    tree: cKDTree | None = None,
    orientations: np.ndarray | None = None,
    obstacles: np.ndarray | None = None,
    chunk: int = 128,
) -> Hands:
    """Collision-free hands with a non-empty closing region around every valid frame.

    Parameters
    ----------
    points : (N, 3) float
        The cloud the hand must not touch (m).
    frames : LocalFrames
        Samples with their normal, curvature axis and binormal.
    gripper : GripperSpec
        A parallel gripper; only its geometry enters (:func:`hand_geometry`).
    params : CandidateParams, optional
    normals : (N, 3) float, optional
        Outward unit normals of ``points`` for the friction-cone counts and the normal channels
        (without them those are zero).
    antipodal : AntipodalParams, optional
        Friction cone of the counts.
    tree : cKDTree, optional
        A KD-tree of ``points`` to reuse.
    orientations : (O,) float, optional
        Angles ``theta`` about the axis (rad); default :func:`hand_orientations` of
        ``params.num_orientations``.
    obstacles : (K, 3) float, optional
        Points the fingers and the base must not touch either (the rest of the scene: a tote's
        floor and walls), which never count in the closing region (m).
    chunk : int
        Samples per batch (bounds memory; the result does not depend on it).

    Returns
    -------
    Hands
        At most one hand per (sample, orientation), ordered by sample then orientation.

    References
    ----------
    Thesis section 3.1.2 (conditions 1-3 of the hand sample set), Eq. 3.6.
    """
    p = params or CandidateParams()
    geo = hand_geometry(gripper, p)
    pts = np.asarray(points, dtype=np.float64)
    nrm = None if normals is None else np.nan_to_num(np.asarray(normals, dtype=np.float64))
    if tree is None:
        tree = cKDTree(pts)
    w, t, L, h, bd = geo.opening, geo.finger_thickness, geo.length, geo.height, geo.base_depth
    b0 = p.init_bite
    max_depth = p.max_depth if p.max_depth is not None else w + b0
    z_hi = max(min(L, max_depth), b0)
    depths = np.arange(b0, z_hi + 1e-9, p.depth_step)
    z_lo = b0 - L - bd
    xr = w + t
    reach = float(np.sqrt(xr ** 2 + max(abs(z_lo), z_hi) ** 2 + (h / 2) ** 2))
    cell = p.bin_size
    # real bins 1..nbx (1..nbz); bins 0 and nbx + 1 collect the points outside (never read)
    nbx = int(np.ceil(2 * xr / cell))
    nbz = int(np.ceil((z_hi - z_lo) / cell))
    gx, gz = nbx + 2, nbz + 2
    half = w / 2
    ncx = max(int(round(w / cell)), 1)  # closing-region crop: columns across, rows along
    ncz = max(int(round(L / cell)), 1)
    sel = np.flatnonzero(frames.valid)
    if not len(sel):
        return Hands.empty(geo, ncz, ncx)
    n_pl = p.num_placements
    offsets = np.linspace(-half, half, n_pl + 2)[1:-1] if n_pl > 1 else np.zeros(1)
    thetas = hand_orientations(p.num_orientations) if orientations is None else np.asarray(orientations, np.float64)
    n_or = len(thetas)
    obs_tree = None
    if obstacles is not None and len(obstacles):
        obs = np.asarray(obstacles, dtype=np.float64)
        lo, hi = frames.points[sel].min(0) - reach, frames.points[sel].max(0) + reach
        obs = obs[np.all((obs >= lo) & (obs <= hi), axis=1)]
        obs_tree = cKDTree(obs) if len(obs) else None
    ct, st = np.cos(thetas).astype(np.float32), np.sin(thetas).astype(np.float32)

    def xb(x: np.ndarray, up: bool) -> np.ndarray:  # bin bound: first touching (up=False) / one past last
        f = np.ceil if up else np.floor
        return np.clip(f((x + xr) / cell).astype(np.int64), 0, nbx) + 1

    def zb(z: np.ndarray, up: bool) -> np.ndarray:
        f = np.ceil if up else np.floor
        return np.clip(f((z - z_lo) / cell).astype(np.int64), 0, nbz) + 1

    # bin bounds of fingers, base and closing region for every placement (P,) and depth (P, D)
    lf0, lf1 = xb(offsets - half - t, False), xb(offsets - half, True)
    rf0, rf1 = xb(offsets + half, False), xb(offsets + half + t, True)
    cl0 = np.clip(np.round((offsets - half + xr) / cell).astype(np.int64), 0, nbx - ncx) + 1  # crop start
    tip = np.broadcast_to(depths[None, :], (n_pl, len(depths)))
    f_z0, f_z1 = zb(tip - L, False), zb(tip, True)
    b_z0, b_z1 = zb(tip - L - bd, False), zb(tip - L, True)
    c_z1 = np.clip(np.round((tip - z_lo) / cell).astype(np.int64), ncz, nbz) + 1  # crop end (fingertips)
    cos_cone = np.float32(np.cos(np.radians((antipodal or AntipodalParams()).friction_cone_deg)))
    n_ch = len(CLOSING_CHANNELS)
    ar_x, ar_z = np.arange(ncx), np.arange(ncz)

    integ_buf = np.zeros((chunk * n_or, gx + 1, gz + 1), dtype=np.int32)  # zero first row / column kept
    grid_buf = np.zeros((n_ch, chunk * n_or, gx, gz), dtype=np.float32)
    outs: dict[str, list[np.ndarray]] = {k: [] for k in ("pose", "sample", "or", "off", "depth", "count", "crop")}
    for start in range(0, len(sel), chunk):  # batches of samples (memory bound), not a loop per sample
        ids = sel[start:start + chunk]
        sp, nn, ax, bn = frames.points[ids], frames.normals[ids], frames.axes[ids], frames.binormals[ids]
        g = len(ids)
        sp_tree = cKDTree(sp)

        def binned(tr: cKDTree, cloud: np.ndarray) -> tuple[np.ndarray, ...]:
            # (sample, point) pairs in reach and inside the slab, their flat grid cell per orientation
            pairs = sp_tree.sparse_distance_matrix(tr, reach, output_type="ndarray")
            row, col = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
            d = cloud[col] - sp[row]
            slab = np.abs(np.einsum("ij,ij->i", d, ax[row])) <= h / 2
            row, col, d = row[slab], col[slab], d[slab]
            qb = np.einsum("ij,ij->i", d, bn[row]).astype(np.float32)[:, None]
            qn = np.einsum("ij,ij->i", d, nn[row]).astype(np.float32)[:, None]
            X = qb * ct + qn * st  # (pairs, O) hand-frame coordinates for every orientation
            Z = qb * st - qn * ct
            bx = np.clip(np.floor((X + np.float32(xr)) * np.float32(1 / cell)), -1, nbx).astype(np.int64) + 1
            bz = np.clip(np.floor((Z - np.float32(z_lo)) * np.float32(1 / cell)), -1, nbz).astype(np.int64) + 1
            return row, col, (((row[:, None] * n_or + np.arange(n_or)) * gx + bx) * gz + bz).ravel()

        row, col, flat = binned(tree, pts)
        n_grid = g * n_or
        size = n_grid * gx * gz
        grids = grid_buf[:, :n_grid]
        grids[0] = np.bincount(flat, minlength=size).reshape(n_grid, gx, gz)
        if nrm is not None:
            pn = nrm[col]
            nb_ = np.einsum("ij,ij->i", pn, bn[row]).astype(np.float32)[:, None]
            nn_ = np.einsum("ij,ij->i", pn, nn[row]).astype(np.float32)[:, None]
            minus, plus = cone_hits(nb_ * ct + nn_ * st, cos_cone)
            grids[1] = np.bincount(flat, weights=minus.ravel(), minlength=size).reshape(n_grid, gx, gz)
            grids[2] = np.bincount(flat, weights=plus.ravel(), minlength=size).reshape(n_grid, gx, gz)
        integ = integ_buf[:n_grid]
        np.cumsum(grids[0], axis=2, dtype=np.int32, out=integ[:, 1:, 1:])
        np.cumsum(integ[:, 1:, 1:], axis=1, dtype=np.int32, out=integ[:, 1:, 1:])
        occ = integ
        if obs_tree is not None:  # the obstacles only block the fingers and the base
            occ = np.zeros_like(integ)
            o_flat = binned(obs_tree, obs)[2]
            np.cumsum(np.bincount(o_flat, minlength=size).reshape(n_grid, gx, gz), axis=2, dtype=np.int32,
                      out=occ[:, 1:, 1:])
            np.cumsum(occ[:, 1:, 1:], axis=1, dtype=np.int32, out=occ[:, 1:, 1:])
            occ += integ
        coll = (_rect(occ, lf0, lf1, f_z0, f_z1) + _rect(occ, rf0, rf1, f_z0, f_z1)
                + _rect(occ, lf0, rf1, b_z0, b_z1))  # (G, P, D)
        free = np.cumprod(coll == 0, axis=2).astype(bool)
        n_free = free.sum(2)  # (G, P)
        dsel = np.maximum(n_free - 1, 0)
        ze = c_z1[np.arange(n_pl)[None, :], dsel]  # (G, P) crop end row
        gi = np.arange(n_grid)[:, None]
        xa, xe = cl0[None, :], cl0[None, :] + ncx
        cnt = integ[gi, xe, ze] - integ[gi, xa, ze] - integ[gi, xe, ze - ncz] + integ[gi, xa, ze - ncz]
        ok = (n_free > 0) & (cnt >= p.min_closing_points)
        # most enclosed points, then the most central placement
        rank = np.where(ok, cnt.astype(np.float64) - 1e-3 * np.abs(offsets)[None, :] / max(half, 1e-9), -np.inf)
        best = np.argmax(rank, axis=1)
        has = np.isfinite(rank[np.arange(n_grid), best])
        if not has.any():
            continue
        gk = np.flatnonzero(has)
        bk = best[gk]
        off = offsets[bk]
        dep = depths[dsel[gk, bk]]
        x0 = cl0[bk]
        z1 = ze[gk, bk]
        # closing-region crop: rows from the fingertips backwards, columns from the -x finger
        crop = grids[:, gk[:, None, None], x0[:, None, None] + ar_x[None, None, :], (z1 - 1)[:, None, None]
                     - ar_z[None, :, None]]  # (C, M, R, W)
        s_loc, o_loc = gk // n_or, gk % n_or
        xdir = ct[o_loc, None] * bn[s_loc] + st[o_loc, None] * nn[s_loc]
        zdir = st[o_loc, None] * bn[s_loc] - ct[o_loc, None] * nn[s_loc]
        pose = np.zeros((len(gk), 4, 4))
        pose[:, :3, 0], pose[:, :3, 1], pose[:, :3, 2] = xdir, ax[s_loc], zdir
        pose[:, :3, 3] = sp[s_loc] + off[:, None] * xdir + dep[:, None] * zdir
        pose[:, 3, 3] = 1.0
        outs["pose"].append(pose)
        outs["sample"].append(ids[s_loc])
        outs["or"].append(o_loc)
        outs["off"].append(off)
        outs["depth"].append(dep)
        outs["count"].append(cnt[gk, bk])
        outs["crop"].append(np.moveaxis(crop, 0, 1))
    if not outs["pose"]:
        return Hands.empty(geo, ncz, ncx)
    closing = np.concatenate(outs["crop"])
    occupied = closing[:, 0].sum(1) > 0  # (M, W) columns holding points
    first = np.argmax(occupied, axis=1)
    last = ncx - 1 - np.argmax(occupied[:, ::-1], axis=1)
    widths = np.clip((last - first + 1) * cell, gripper.min_opening, gripper.max_opening)
    cone = np.rint(closing[:, 1:3].sum((2, 3))).astype(np.int64)
    return Hands(np.concatenate(outs["pose"]), np.concatenate(outs["sample"]), np.concatenate(outs["or"]),
                 np.concatenate(outs["off"]), np.concatenate(outs["depth"]), widths,
                 np.concatenate(outs["count"]).astype(np.int64), cone, closing, geo)
