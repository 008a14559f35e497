"""The swept tool volume against observed points and workspace walls: one vectorised test.

A grasp is executed as a straight move along the approach (tool z) from the pre-grasp, ``D`` back,
to the grasp pose.  Every part of the tool is a box or a cylinder whose axis is the tool z axis, so
the volume it sweeps over that move is the same part stretched ``D`` further back.  The test is
therefore a static point-in-primitive test in each grasp's tool frame (z = approach, x = closing,
origin at the contact; negative z is behind the contact):

* **fingers** (parallel): ``w/2 <= |x| <= w/2 + finger_thickness``, ``|y| <= finger_depth/2``,
  ``-finger_length - D <= z <= 0``, with ``w`` the grasp's opening (default: the maximum);
* **cup** (suction): ``x^2 + y^2 <= r_cup^2``, ``-cup_length - D <= z <= 0``;
* **body**: the palm box behind the finger bases (or the cup) and the wrist cylinder behind it
  (:class:`~graspkit.grippers.GripperSpec` ``palm_*``, ``wrist_*``), both swept the same way.

Every part grows by ``margin`` outwards, except where the tool is meant to touch:

* the **closing region** between the open fingers (``|x| < w/2``) is never a collision: the item
  belongs there;
* the **item's own surface at the contact**: for suction, points less than ``contact_tolerance``
  behind the lip plane (the surface the lip seals on, a curved face's sag under the cup, and a
  bellows' compression) are not collisions; for fingers, points less than ``tip_tolerance`` behind the
  fingertips are not (0 by default; a soft item the tips press into passes its pinch depth).

Walls (:class:`Walls`) are half-spaces, each optionally limited to below a rim height; the tool must
stay ``margin`` inside every one of them.  They are tested on points sampled on the swept parts'
edges (corners and every ``wall_step`` along the edges; cylinders as their circumscribed
octagons), which is exact for unbounded planes and within ``wall_step`` at a rim.

**Unseen space** (:class:`graspkit.visibility.UnseenSpace`) is what a camera above the scene did not
see: the space below each observed surface, the holes a depth camera leaves on steep walls, and,
beyond a walled frame, everything (a tote's upper walls, out of view).  It is a height map along
``up``, and the swept tool must stay above it.

Speed: the obstacle points are binned once into cubic cells (:class:`ObstacleIndex`).  Cell
centres are tested first against the tool grown by the cell's half diagonal (a conservative
prefilter); only the points of the cells that may touch the tool are tested exactly.  Poses go in
blocks, so memory stays bounded.

References
----------
Thesis sections 3.2.1 (Tables 3.1 and 3.2: the tool lengths) and 4.1.3 (grasps judged in the whole
scene); ten Pas and Platt, "Using geometry to detect grasp poses in 3D point clouds" (the closing
region of a parallel hand).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ._threads import blas_limit
from .errors import InvalidParameterError
from .grippers import GripperSpec
from .transforms import check_pose
from .visibility import UnseenSpace, dot3

__all__ = ["SweepParams", "ObstacleIndex", "Walls", "UnseenSpace", "SweepResult", "swept_collisions",
           "candidate_pairs", "tool_part_codes", "local_pairs", "frame_coordinates", "half_openings", "FREE",
           "FINGERS", "CUP", "BODY", "WALL", "UNSEEN", "REASON_NAMES"]

#: Reason codes of :class:`SweepResult` (the first part hit, in this order of precedence).
FREE, FINGERS, CUP, BODY, WALL, UNSEEN = 0, 1, 2, 3, 4, 5
REASON_NAMES = {FINGERS: "fingers", CUP: "cup", BODY: "body", WALL: "wall", UNSEEN: "unseen"}

_BLOCK_PAIRS = 1_000_000  # (pose, point) pairs per vectorised block


@dataclass(frozen=True)
class SweepParams:
    """Constants of the swept-volume test (metres).

    Parameters
    ----------
    approach_distance : float
        Pre-grasp stand-off along the approach: the sweep starts this far back (10 cm).
    margin : float
        Clearance the tool keeps from every obstacle point and wall: 5 mm, about the depth noise of
        a structured-light camera at 0.5-1 m plus half a 5 mm voxel.
    contact_tolerance : float
        Suction: points less than this behind the lip plane, inside the cup, are the surface the
        cup seals on (1 cm: a bellows cup's compression plus a curved face's sag).
    tip_tolerance : float
        Parallel: points less than this behind the fingertips are not collisions (0 m; soft items
        the tips press into pass their pinch depth).
    cell : float
        Edge of the prefilter cells of :class:`ObstacleIndex` (2 cm).
    wall_step : float
        Spacing of the wall-test samples along the tool's edges (1 cm).
    unseen : bool
        Where the planners get ``obstacles`` (the rest of the frame), also keep the swept tool out of
        the space the camera did not see (:class:`UnseenSpace`); True by default.
    """

    approach_distance: float = 0.10
    margin: float = 0.005
    contact_tolerance: float = 0.01
    tip_tolerance: float = 0.0
    cell: float = 0.02
    wall_step: float = 0.01
    unseen: bool = True

    def __post_init__(self) -> None:
        for name, hi in (("approach_distance", 1.0), ("margin", 0.1), ("contact_tolerance", 0.1),
                         ("tip_tolerance", 0.2)):
            v = getattr(self, name)
            if not np.isfinite(v) or not 0 <= v <= hi:
                raise InvalidParameterError(f"SweepParams.{name} must be in [0, {hi}] m, got {v!r}")
        for name in ("cell", "wall_step"):
            v = getattr(self, name)
            if not np.isfinite(v) or not 1e-3 <= v <= 0.2:
                raise InvalidParameterError(f"SweepParams.{name} must be in [0.001, 0.2] m, got {v!r}")


class ObstacleIndex:
    """Obstacle points binned into cubic cells, built once and reused over many sweeps.

    Parameters
    ----------
    points : (P, 3) float
        Obstacle points (non-finite rows are dropped), metres.
    cell : float
        Cell edge (m).
    """

    __slots__ = ("points", "cell", "centres", "order", "starts", "counts")

    def __init__(self, points: Any, cell: float = 0.02) -> None:
        pts = np.asarray(points, dtype=np.float64)
        if pts.size == 0:
            pts = pts.reshape(0, 3)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InvalidParameterError(f"obstacles must be an (P, 3) array, got shape {pts.shape}")
        if not np.isfinite(cell) or cell <= 0:
            raise InvalidParameterError(f"cell must be > 0 m, got {cell!r}")
        pts = pts[np.isfinite(pts).all(axis=1)]
        self.points = pts
        self.cell = float(cell)
        if not len(pts):
            self.centres = np.zeros((0, 3))
            self.order = self.starts = self.counts = np.zeros(0, dtype=np.intp)
            return
        ijk = np.floor(pts / cell).astype(np.int64)
        ijk -= ijk.min(axis=0)
        dims = ijk.max(axis=0) + 1
        key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
        self.order = np.argsort(key, kind="stable")
        ks = key[self.order]
        first = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
        self.starts = first.astype(np.intp)
        self.counts = np.diff(np.r_[first, len(ks)]).astype(np.intp)
        self.centres = (np.floor(pts[self.order[first]] / cell) + 0.5) * cell

    def __len__(self) -> int:
        return len(self.points)

    @property
    def half_diagonal(self) -> float:
        """Radius of the ball around a cell centre that holds the whole cell (m)."""
        return 0.5 * np.sqrt(3.0) * self.cell

    def expand(self, pose_idx: np.ndarray, cell_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(pose, cell) pairs to (pose, point) pairs: the points of each cell."""
        n = self.counts[cell_idx]
        total = int(n.sum())
        rep_pose = np.repeat(pose_idx, n)
        offs = np.arange(total) - np.repeat(np.cumsum(n) - n, n)
        return rep_pose, self.order[np.repeat(self.starts[cell_idx], n) + offs]


@dataclass(frozen=True)
class Walls:
    """Workspace walls: half-spaces ``n . x + d >= 0`` (the free side), each a wall below a rim only.

    Attributes
    ----------
    planes : (W, 4) float
        ``[nx, ny, nz, d]`` with unit ``n`` pointing into the free space.
    up : (3,) float
        Direction the rim heights are measured along.
    top : (W,) float
        A plane is a wall only where ``up . x < top`` (``inf``: everywhere).
    """

    planes: np.ndarray
    up: np.ndarray
    top: np.ndarray

    @classmethod
    def from_planes(cls, planes: Any) -> "Walls":
        """Unbounded planes ``(W, 4)`` ``[nx, ny, nz, d]``; the normals are normalised."""
        p = np.asarray(planes, dtype=np.float64).reshape(-1, 4)
        if not np.isfinite(p).all():
            raise InvalidParameterError("wall planes must be finite [nx, ny, nz, d] rows")
        norm = np.linalg.norm(p[:, :3], axis=1)
        if (norm < 1e-9).any():
            raise InvalidParameterError("wall planes need non-zero normals")
        p = p / norm[:, None]
        return cls(p, np.array([0.0, 0.0, 1.0]), np.full(len(p), np.inf))

    @classmethod
    def box(cls, box2cloud: Any, size: Any, *, open_top: bool = True) -> "Walls":
        """The inside of a box (a tote): ``box2cloud`` puts the box frame's origin at the centre of the
        floor with z up; ``size`` is the inner (x, y, z) size in metres.  With ``open_top`` the side
        walls end at the rim and there is no lid."""
        T = check_pose(box2cloud, name="box2cloud")
        s = np.asarray(size, dtype=np.float64).reshape(-1)
        if s.shape != (3,) or not np.isfinite(s).all() or (s <= 0).any():
            raise InvalidParameterError(f"box size must be three lengths > 0 m, got {size!r}")
        R, o = T[:3, :3], T[:3, 3]
        ex, ey, ez = R[:, 0], R[:, 1], R[:, 2]
        rows, tops = [np.r_[ez, -ez @ o]], [np.inf]  # the floor
        rim = float(ez @ o + s[2])
        for axis, half in ((ex, s[0] / 2), (ey, s[1] / 2)):
            for sgn in (1.0, -1.0):
                n = -sgn * axis  # points back into the box
                rows.append(np.r_[n, -(n @ o) + half])
                tops.append(rim if open_top else np.inf)
        if not open_top:
            rows.append(np.r_[-ez, ez @ o + s[2]])
            tops.append(np.inf)
        return cls(np.array(rows), ez.copy(), np.array(tops))


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`swept_collisions`.

    Attributes
    ----------
    hit : (M,) bool
        The swept tool meets an obstacle point or a wall.
    reason : (M,) int8
        :data:`FREE`, :data:`FINGERS`, :data:`CUP`, :data:`BODY`, :data:`WALL` or :data:`UNSEEN` (first
        in that order).
    """

    hit: np.ndarray
    reason: np.ndarray

    def counts(self) -> dict[str, int]:
        """Number of colliding grasps per reason name."""
        return {name: int((self.reason == code).sum()) for code, name in REASON_NAMES.items()
                if (self.reason == code).any()}


def tool_part_codes(x: np.ndarray, y: np.ndarray, z: np.ndarray, half_w: np.ndarray, g: GripperSpec,
                p: SweepParams, grow: float) -> np.ndarray:
    """Part of the swept tool each tool-frame point lies in: 0 (none), FINGERS, CUP or BODY.

    ``x, y, z`` are tool-frame coordinates (any shape), ``half_w`` the half opening (broadcast).
    Every bound is grown by ``grow`` (m), the exempt closing region and contact band shrunk by it
    (a conservative prefilter for points within ``grow`` of the coordinates given)."""
    D, m = p.approach_distance, p.margin
    r2 = x * x + y * y
    ax = np.abs(x)
    head = g.head_length
    code = np.zeros(x.shape, dtype=np.int8)
    z_palm = -head
    z_wrist = -head - g.palm_length
    if g.wrist_length > 0:
        rw = g.wrist_radius + m + grow
        hit = (r2 <= rw * rw) & (z <= z_wrist + m + grow) & (z >= z_wrist - g.wrist_length - D - m - grow)
        code[hit] = BODY
    if g.palm_length > 0:
        hit = ((ax <= g.palm_width / 2 + m + grow) & (np.abs(y) <= g.palm_depth / 2 + m + grow)
               & (z <= z_palm + m + grow) & (z >= z_palm - g.palm_length - D - m - grow))
        code[hit] = BODY
    if g.is_suction:
        rc = g.cup_radius + m + grow
        hit = (r2 <= rc * rc) & (z <= -p.contact_tolerance + grow) & (z >= -head - D - m - grow)
        code[hit] = CUP
    else:
        hit = ((ax >= half_w - grow) & (ax <= half_w + g.finger_thickness + m + grow)
               & (np.abs(y) <= g.finger_depth / 2 + m + grow)
               & (z <= m - p.tip_tolerance + grow) & (z >= -head - D - m - grow))
        code[hit] = FINGERS
    return code


def frame_coordinates(poses: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y, z (B, P) of points in each pose's frame (one matrix product)."""
    B = len(poses)
    R = poses[:, :3, :3]
    axes = R.transpose(2, 0, 1).reshape(3 * B, 3)  # rows: x axes of all poses, then y, then z
    off = np.einsum("bj,bji->ib", poses[:, :3, 3], R).reshape(-1, 1)
    g = axes @ pts.T - off  # (3B, P)
    return g[:B], g[B:2 * B], g[2 * B:]


def _bounds(g: GripperSpec, half_w: np.ndarray, p: SweepParams, grow: float) -> tuple[float, float, float]:
    """A cylinder about the tool axis holding the whole grown swept tool: z range and squared radius."""
    m = p.margin + grow
    zmax = m
    zmin = -g.body_length - p.approach_distance - m
    r = [g.cup_radius if g.is_suction else np.hypot(float(half_w.max()) + g.finger_thickness, g.finger_depth / 2)]
    if g.palm_length > 0:
        r.append(np.hypot(g.palm_width / 2, g.palm_depth / 2))
    r.append(g.wrist_radius)
    return zmax, zmin, (max(r) + m * np.sqrt(2)) ** 2


def local_pairs(poses: np.ndarray, pose_i: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, ...]:
    """x, y, z of ``pts[n]`` in the frame of ``poses[pose_i[n]]``, for (n,) pairs.

    Each rotation entry is gathered from its own contiguous (M,) column, and the points are read
    column by column: one-dimensional gathers, no (n, 9) table."""
    R = poses[:, :3, :3]
    off = np.einsum("bj,bji->ib", poses[:, :3, 3], R)  # (3, M)
    cols = np.ascontiguousarray(R.transpose(1, 2, 0).reshape(9, -1))  # cols[3 j + i] = R[:, j, i]
    px, py, pz = (np.ascontiguousarray(pts[:, j]) for j in range(3))
    return tuple(px * cols[i][pose_i] + py * cols[3 + i][pose_i] + pz * cols[6 + i][pose_i] - off[i][pose_i]
                 for i in range(3))


def _edge_samples(g: GripperSpec, p: SweepParams) -> tuple[np.ndarray, np.ndarray]:
    """Wall-test samples of the swept tool in the tool frame.

    Returns ``q0`` (S, 3) and ``e`` (S,): a sample of a grasp with half opening ``h`` lies at
    ``q0 + h * e * x`` (the fingers move out with the opening; ``e`` is 0 elsewhere)."""
    D, step = p.approach_distance, p.wall_step
    pts, offs = [], []

    def box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, e: float) -> None:
        # the lattice points on the box's twelve edges (two of three coordinates at an extreme)
        n = [max(2, int(np.ceil(ext / step)) + 1) for ext in (x1 - x0, y1 - y0, z1 - z0)]
        u, v, w = np.meshgrid(*(np.linspace(0.0, 1.0, k) for k in n), indexing="ij")
        on_edge = sum(((t == 0) | (t == 1)).astype(int) for t in (u, v, w)) >= 2
        q = np.stack([x0 + u[on_edge] * (x1 - x0), y0 + v[on_edge] * (y1 - y0), z0 + w[on_edge] * (z1 - z0)], axis=-1)
        pts.append(q)
        offs.append(np.full(len(q), e))

    def cylinder(r: float, z0: float, z1: float) -> None:
        nz = max(2, int(np.ceil((z1 - z0) / step)) + 1)
        ang = np.arange(8) * np.pi / 4
        rr = r / np.cos(np.pi / 8)  # circumscribed octagon
        q = np.stack([np.tile(rr * np.cos(ang), nz), np.tile(rr * np.sin(ang), nz),
                      np.repeat(np.linspace(z0, z1, nz), 8)], axis=-1)
        pts.append(q)
        offs.append(np.zeros(len(q)))

    head = g.head_length
    if g.is_suction:
        cylinder(g.cup_radius, -head - D, 0.0)
    else:
        th, hd = g.finger_thickness, g.finger_depth / 2
        box(0.0, th, -hd, hd, -head - D, 0.0, 1.0)
        box(-th, 0.0, -hd, hd, -head - D, 0.0, -1.0)
    if g.palm_length > 0:
        box(-g.palm_width / 2, g.palm_width / 2, -g.palm_depth / 2, g.palm_depth / 2,
            -head - g.palm_length - D, -head, 0.0)
    if g.wrist_length > 0:
        zb = -head - g.palm_length
        cylinder(g.wrist_radius, zb - g.wrist_length - D, zb)
    return np.concatenate(pts), np.concatenate(offs)


def _wall_hits(poses: np.ndarray, g: GripperSpec, half_w: np.ndarray, walls: Walls, p: SweepParams) -> np.ndarray:
    """(M,) bool: a sampled point of the swept tool is less than ``margin`` inside a wall."""
    q0, e = _edge_samples(g, p)
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    M, W = len(poses), len(walls.planes)
    n_loc = np.einsum("mji,wj->mwi", R, walls.planes[:, :3])  # wall normals in each tool frame
    d_loc = t @ walls.planes[:, :3].T + walls.planes[:, 3]  # (M, W)
    s = (n_loc.reshape(M * W, 3) @ q0.T).reshape(M, W, -1)
    s += d_loc[..., None] + (half_w[:, None] * n_loc[..., 0])[..., None] * e
    up_loc = np.einsum("mji,j->mi", R, walls.up)
    h = up_loc @ q0.T + (half_w * up_loc[:, 0])[:, None] * e + (t @ walls.up)[:, None]  # (M, S)
    return ((s < p.margin) & (h[:, None, :] < walls.top[None, :, None])).any(axis=(1, 2))


def _unseen_hits(poses: np.ndarray, g: GripperSpec, half_w: np.ndarray, unseen: UnseenSpace, p: SweepParams,
                 block: int = 64) -> np.ndarray:
    """(M,) bool: a sampled point of the swept tool lies more than ``margin`` below its column's blocked height."""
    q0, e = _edge_samples(g, p)
    out = np.zeros(len(poses), dtype=bool)
    for s in range(0, len(poses), block):
        R, t, hw = poses[s:s + block, :3, :3], poses[s:s + block, :3, 3], half_w[s:s + block]
        q = q0[None] + (hw[:, None] * e[None])[..., None] * np.array([1.0, 0.0, 0.0])
        world = np.einsum("mij,msj->msi", R, q) + t[:, None]
        out[s:s + block] = (dot3(world, unseen.up) < unseen.blocked_height(world) - p.margin).any(axis=1)
    return out


def half_openings(poses: Any, g: GripperSpec, widths: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(M, 4, 4)`` poses and ``(M,)`` half openings (0 for suction; NaN widths = the maximum)."""
    P = check_pose(np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4), name="poses")
    M = len(P)
    if g.is_suction:
        return P, np.zeros(M)
    if widths is None:
        w = np.full(M, g.max_opening)
    else:
        w = np.asarray(widths, dtype=np.float64).reshape(-1)
        if w.shape == (1,):
            w = np.full(M, w[0])
        if w.shape != (M,):
            raise InvalidParameterError(f"widths must have one entry per pose ({M}), got {w.shape[0]}")
        w = np.where(np.isfinite(w), w, g.max_opening)
        if (w < 0).any() or (w > g.max_opening + 1e-9).any():
            raise InvalidParameterError(f"widths must be in [0, {g.max_opening}] m (the gripper's opening), got "
                                        f"[{w.min()}, {w.max()}]")
    return P, w / 2


def swept_collisions(
    poses: Any,
    gripper: GripperSpec,
    obstacles: Any = None,
    *,
    widths: Any = None,
    walls: Walls | None = None,
    unseen: UnseenSpace | None = None,
    params: SweepParams | None = None,
    block: int = 64,
) -> SweepResult:
    """Whether each grasp's tool, swept from the pre-grasp to the grasp, meets an obstacle or a wall.

    Parameters
    ----------
    poses : (M, 4, 4) float
        ``tool2cloud`` grasp poses (z = approach, x = closing, origin at the contact).
    gripper : GripperSpec
        Fingers or cup, palm and wrist.
    obstacles : (P, 3) float or ObstacleIndex, optional
        Points the tool must clear (the rest of the frame; or the item itself, whose points in the
        closing region and at the contact are allowed).  Build an :class:`ObstacleIndex` once to
        test many pose sets against the same points.
    widths : (M,) float or float, optional
        Opening of the fingers on the approach (m); default (and NaN) the gripper's maximum.
    walls : Walls, optional
        Workspace walls the whole swept tool must stay inside.
    unseen : UnseenSpace, optional
        The space the camera did not see: the swept tool's sampled edges (as for ``walls``) must
        stay above it, within ``margin``.
    params : SweepParams, optional
        Stand-off, margin and the contact tolerances.
    block : int
        Poses per prefilter block (bounds memory; the result does not depend on it).

    Returns
    -------
    SweepResult
        ``hit`` (M,) bool and ``reason`` (M,) int8 codes.
    """
    p = params or SweepParams()
    if not isinstance(gripper, GripperSpec):
        raise InvalidParameterError(f"gripper must be a GripperSpec, got {type(gripper).__name__}")
    P, half_w = half_openings(poses, gripper, widths)
    if len(P) == 0:
        return SweepResult(np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int8))
    with blas_limit(1):  # small products: BLAS threads only add synchronisation
        res = _sweep(P, half_w, gripper, obstacles, walls, p, block)
        if unseen is not None:
            free = ~res.hit
            hit = np.zeros(len(P), dtype=bool)
            hit[free] = _unseen_hits(P[free], gripper, half_w[free], unseen, p, block)
            res.reason[hit] = UNSEEN
            res = SweepResult(res.reason != FREE, res.reason)
        return res


def candidate_pairs(poses: np.ndarray, half_w: np.ndarray, gripper: GripperSpec, index: ObstacleIndex,
                    params: SweepParams, *, grow: float = 0.0, whole: bool = False, block: int = 64,
                    return_local: bool = False, depth: float | None = None,
                    room: tuple[float, float] | None = None) -> tuple[np.ndarray, ...]:
    """(pose, point) index pairs of the points that may lie in the swept tool grown by ``grow``.

    Parameters
    ----------
    poses : (M, 4, 4) float
    half_w : (M,) float
        Half openings (m).
    gripper : GripperSpec
    index : ObstacleIndex
    params : SweepParams
    grow : float
        Extra growth of every part (m): the room a perturbed pose may move.
    whole : bool
        Keep every point in the bounding cylinder of the tool (the closing region and the contact
        band included), instead of only those in a part.
    block : int
        Poses per block.

    return_local : bool
        Also return the points' tool-frame coordinates.
    depth : float, optional
        With ``whole``: keep only points less than ``depth + grow`` behind the contact.
    room : (float, float), optional
        Without ``whole``: a point at distance ``s`` from the tool centre point needs only
        ``min(grow, a + b s)`` of growth (a rotation error moves far tool points more than near
        ones); ``grow`` stays the bound of the whole tool.

    Returns
    -------
    pose_idx, point_idx : (n,) intp
    x, y, z : (n,) float
        With ``return_local``.
    """
    M = len(poses)
    none = (np.zeros(0, np.intp), np.zeros(0, np.intp)) + ((np.zeros(0),) * 3 if return_local else ())
    if not len(index) or not M:
        return none
    g_cell = grow + index.half_diagonal
    zmax, zmin, rmax2 = _bounds(gripper, half_w, params, g_cell)
    z_floor = -np.inf if (depth is None or not whole) else -depth - grow
    zmin = max(zmin, z_floor - index.half_diagonal)
    pose_out, pt_out, loc_out = [], [], []
    for a in range(0, M, max(1, int(block))):
        blk = slice(a, min(a + int(block), M))
        x, y, z = frame_coordinates(poses[blk], index.centres)
        bi, ci = np.nonzero((z <= zmax) & (z >= zmin) & (x * x + y * y <= rmax2))
        if not whole:
            cx, cy, cz = x[bi, ci], y[bi, ci], z[bi, ci]
            gc = g_cell if room is None else np.minimum(
                grow, room[0] + room[1] * (np.sqrt(cx * cx + cy * cy + cz * cz) + index.half_diagonal)
            ) + index.half_diagonal
            near = tool_part_codes(cx, cy, cz, half_w[bi + a], gripper, params, gc)
            bi, ci = bi[near > 0], ci[near > 0]
        pi, qi = index.expand(bi + a, ci)
        for s in range(0, len(pi), _BLOCK_PAIRS):  # exact test of the points, in bounded blocks
            ps, qs = pi[s:s + _BLOCK_PAIRS], qi[s:s + _BLOCK_PAIRS]
            px, py, pz = local_pairs(poses, ps, index.points[qs])
            if whole:
                zx, zn, r2 = _bounds(gripper, half_w, params, grow)
                keep = (pz <= zx) & (pz >= max(zn, z_floor)) & (px * px + py * py <= r2)
            else:
                gp = grow if room is None else np.minimum(
                    grow, room[0] + room[1] * np.sqrt(px * px + py * py + pz * pz))
                keep = tool_part_codes(px, py, pz, half_w[ps], gripper, params, gp) > 0
            pose_out.append(ps[keep])
            pt_out.append(qs[keep])
            if return_local:
                loc_out.append(np.stack([px[keep], py[keep], pz[keep]], axis=-1))
    if not pose_out:
        return none
    out = (np.concatenate(pose_out), np.concatenate(pt_out))
    if return_local:
        loc = np.concatenate(loc_out)
        out += (loc[:, 0], loc[:, 1], loc[:, 2])
    return out


def _sweep(P: np.ndarray, half_w: np.ndarray, gripper: GripperSpec, obstacles: Any, walls: Walls | None,
           p: SweepParams, block: int) -> SweepResult:
    M = len(P)
    reason = np.zeros(M, dtype=np.int8)
    body = np.zeros(M, dtype=bool)
    head = np.zeros(M, dtype=bool)
    if obstacles is not None:
        index = obstacles if isinstance(obstacles, ObstacleIndex) else ObstacleIndex(obstacles, p.cell)
        pi, qi, x, y, z = candidate_pairs(P, half_w, gripper, index, p, block=block, return_local=True)
        if len(pi):
            code = tool_part_codes(x, y, z, half_w[pi], gripper, p, 0.0)
            head[pi[(code == FINGERS) | (code == CUP)]] = True
            body[pi[code == BODY]] = True
    wall = _wall_hits(P, gripper, half_w, walls, p) if walls is not None else np.zeros(M, dtype=bool)
    reason[wall] = WALL
    reason[body] = BODY
    reason[head] = CUP if gripper.is_suction else FINGERS
    return SweepResult(reason != FREE, reason)
