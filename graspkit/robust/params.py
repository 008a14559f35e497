"""Constants of the robust model, the arm's pose errors, and the item's mass from its segment.

References
----------
Mahler et al., "Dex-Net 2.0" (RSS 2017); thesis section 5.3 (Baxter's 1 cm error).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import binary_dilation
from scipy.spatial import ConvexHull, QhullError

from ..cloud.types import PointsLike, as_points
from .._validate import as_rng, check_up
from ..errors import InvalidParameterError
from ..visibility import dot3
from ..transforms import matrix_from_axis_angle, orthonormal_axis

__all__ = ["RobustParams", "perturbations", "estimate_mass", "check_imprecision", "support_level", "TopMap"]


@dataclass(frozen=True)
class RobustParams:
    """Constants of the robust model (SI units; sources in docs/robust.md).

    Parameters
    ----------
    vacuum_pressure_pa : float
        Pressure difference under a sealed cup: 60 kPa, the design value of suction-cup catalogues
        for non-porous goods (Schmalz, "Vacuum components" sizing: forces quoted at -0.6 bar).
    cup_friction : float
        Lip friction on packaging: 0.5, the catalogue's design value for dry surfaces.
    lift_accel : float
        Upward acceleration of the lift (m/s^2), added to gravity: 1.0 (assumption: a brisk lift).
    safety_factor : float
        A wrench using more than ``1 / safety_factor`` of a capacity starts to count as risky; at
        full use it fails (1.5, the catalogue's minimum safety factor).
    seal_tolerance : float
        Largest distance of a lip point's surface from the fitted seal plane that the lip still
        conforms to (m): 3 mm (assumption: a 3.5 cm bellows cup).
    max_seal_tilt_deg : float
        Largest angle between the surface and the cup the bellows follows: 30 (bellows cups'
        angle compensation, catalogue range 20-30 degrees).
    lip_directions, lip_radii : int
        Lip samples: directions around the hole, radii across the lip.
    height_cell : float
        Smallest cell of the local height maps (m); a sparser cloud gets its median distance to
        the 6th neighbour (about 1.4 point spacings).
    density : float
        Item density when no ``mass`` is given (kg/m^3): 250, the median over the 40 ARC'17 catalog
        items of official weight over convex-hull volume (command in docs/robust.md).
    density_log_sd : float
        Spread of the density prior: the standard deviation of its natural log, 1.0, that of the same
        40 catalog items (official weight over convex-hull volume; quartiles 101 and 450 kg/m^3).
        Without ``mass``, the density is log-normal with median ``density`` and this spread, and
        the suction wrench factor is the chance that the item is light enough for the seal.
    soft_share : float
        Chance that an unnamed item is soft when the caller does not say (``soft=None``): 0.25, the
        share of deformable items among the 40 catalog items.  Geometry does not tell a cloth from
        a book in a depth image (docs/robust.md), so a default pinch is judged as soft with this
        chance and as a rigid antipodal grasp otherwise.
    porous_if_soft : float
        Chance that a soft item's surface leaks air through (fabric, mesh, sponge): 0.4, 4 of the
        10 deformable catalog items are porous.
    porous_if_rigid : float
        The same for a rigid item: 1/30, 1 of the 30 rigid catalog items (the mesh cup).  Depth
        shows no material, so every suction ``p_success`` is multiplied by the chance that the
        surface seals, ``1 - (s * porous_if_soft + (1 - s) * porous_if_rigid)`` with ``s`` the
        chance that the item is soft (:meth:`porous_chance`); at ``s = soft_share`` that is
        ``1 - 0.125``, the catalog's 5 porous items of 40.
    max_mass : float
        Cap on the estimated mass (kg): 2.0 (assumption: twice the heaviest catalog item, 0.95 kg).
    min_mass : float
        Floor on the estimated mass (kg): 0.02.
    finger_friction : float
        Finger friction on packaging: 0.35 (assumption: plastic on cardboard or film, 0.3-0.5 in
        published tables), cone half angle ``atan(0.35)`` = 19.3 degrees.
    pad_depth : float
        Points within this of a finger's first contact form its contact patch (m): 3 mm.
    contact_depth : float
        Deepest contact behind the fingertips that counts (m), at most the finger length: 5 cm.
    min_contact_points : int
        Fewest observed points in the closing region for a grasp to hold anything.
    soft_reach : float
        Soft items: the tips must end at most this above the material's top (m): 2 mm.
    floor_clearance : float
        Soft items: the tips must stay this far above the support (m): 3 mm.
    voxel : float
        The segment is voxel-averaged at this size before the local analysis (m): 4 mm.
    """

    vacuum_pressure_pa: float = 60e3
    cup_friction: float = 0.5
    lift_accel: float = 1.0
    safety_factor: float = 1.5
    seal_tolerance: float = 0.003
    max_seal_tilt_deg: float = 30.0
    lip_directions: int = 16
    lip_radii: int = 3
    height_cell: float = 0.004
    density: float = 250.0
    density_log_sd: float = 1.0
    soft_share: float = 0.25
    porous_if_soft: float = 0.4
    porous_if_rigid: float = 1.0 / 30.0
    max_mass: float = 2.0
    min_mass: float = 0.02
    finger_friction: float = 0.35
    pad_depth: float = 0.003
    contact_depth: float = 0.05
    min_contact_points: int = 3
    soft_reach: float = 0.002
    floor_clearance: float = 0.003
    voxel: float = 0.004

    def __post_init__(self) -> None:
        for name, lo, hi in (("vacuum_pressure_pa", 1e3, 101325.0), ("cup_friction", 0.0, 3.0),
                             ("lift_accel", 0.0, 20.0), ("safety_factor", 1.0, 10.0),
                             ("seal_tolerance", 1e-4, 0.02), ("max_seal_tilt_deg", 1.0, 89.0),
                             ("height_cell", 1e-3, 0.02), ("density", 1.0, 2e4), ("density_log_sd", 0.0, 3.0),
                             ("soft_share", 0.0, 1.0), ("porous_if_soft", 0.0, 1.0),
                             ("porous_if_rigid", 0.0, 1.0),
                             ("max_mass", 1e-3, 100.0),
                             ("min_mass", 1e-4, 100.0), ("finger_friction", 0.01, 3.0), ("pad_depth", 1e-4, 0.02),
                             ("contact_depth", 1e-3, 0.5), ("soft_reach", 0.0, 0.05),
                             ("floor_clearance", 0.0, 0.05), ("voxel", 1e-3, 0.02)):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v) or not lo <= v <= hi:
                raise InvalidParameterError(f"RobustParams.{name} must be in [{lo}, {hi}], got {v!r}")
        for name, lo in (("lip_directions", 6), ("lip_radii", 1), ("min_contact_points", 1)):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < lo:
                raise InvalidParameterError(f"RobustParams.{name} must be an int >= {lo}, got {v!r}")
        if self.min_mass > self.max_mass:
            raise InvalidParameterError(f"RobustParams.min_mass ({self.min_mass}) must not exceed max_mass "
                                        f"({self.max_mass})")

    def porous_chance(self, soft: float) -> float:
        """Chance that the surface leaks, for an item that is soft with chance ``soft``."""
        return float(soft) * self.porous_if_soft + (1.0 - float(soft)) * self.porous_if_rigid


def check_imprecision(imprecision: Any) -> tuple[float, float]:
    try:
        pos, rot = (float(v) for v in imprecision)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"imprecision must be (position_m, rotation_deg), got {imprecision!r}") from None
    if not (np.isfinite(pos) and 0 <= pos <= 0.1 and np.isfinite(rot) and 0 <= rot <= 30):
        raise InvalidParameterError(f"imprecision must be (position in [0, 0.1] m, rotation in [0, 30] deg), "
                                    f"got {imprecision!r}")
    return pos, rot


def perturbations(imprecision: Any = (0.01, 2.0), samples: int = 16, rng: None | int | np.random.Generator = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The pose errors of one call: ``samples`` translations and rotations, drawn once.

    Parameters
    ----------
    imprecision : (float, float)
        RMS position error (m) and RMS rotation error (deg) of the arm.
    samples : int
        K, the number of perturbed poses (antithetic pairs; an odd K adds one unpaired draw).
    rng : None, int or Generator

    Returns
    -------
    dp : (K, 3) float
        Translations in the cloud frame (m).
    dR : (K, 3, 3) float
        Rotations in the tool frame, about the tool centre point.
    """
    pos, rot = check_imprecision(imprecision)
    if not isinstance(samples, (int, np.integer)) or not 1 <= samples <= 4096:
        raise InvalidParameterError(f"samples must be an int in [1, 4096], got {samples!r}")
    gen = as_rng(rng)
    half = (int(samples) + 1) // 2
    base = gen.standard_normal((half, 6))
    draws = np.concatenate([base, -base])[: int(samples)]
    dp = draws[:, :3] * (pos / np.sqrt(3.0))
    rotvec = draws[:, 3:] * (np.deg2rad(rot) / np.sqrt(3.0))
    angle = np.linalg.norm(rotvec, axis=1)
    axis = np.where(angle[:, None] > 1e-15, rotvec / np.maximum(angle, 1e-15)[:, None], np.array([0.0, 0.0, 1.0]))
    return dp, matrix_from_axis_angle(axis, angle)


class TopMap:
    """The item's highest point per cell of a grid perpendicular to ``up``."""

    def __init__(self, pts: np.ndarray, up: np.ndarray, cell: float) -> None:
        self.up, self.cell = up, cell
        self.e1 = orthonormal_axis(up)
        self.e2 = np.cross(up, self.e1)
        uv = np.stack([pts @ self.e1, pts @ self.e2], axis=-1)
        self.lo = uv.min(axis=0) - cell
        ij = np.floor((uv - self.lo) / cell).astype(np.intp)
        self.shape = tuple(int(v) for v in ij.max(axis=0) + 2)
        top = np.full(self.shape[0] * self.shape[1], -np.inf)
        np.maximum.at(top, ij[:, 0] * self.shape[1] + ij[:, 1], pts @ up)
        self.top = np.where(np.isfinite(top), top, np.nan).reshape(self.shape)

    def lookup(self, uv: np.ndarray) -> np.ndarray:
        ij = np.floor((uv - self.lo) / self.cell).astype(np.intp)
        ok = (ij[..., 0] >= 0) & (ij[..., 0] < self.shape[0]) & (ij[..., 1] >= 0) & (ij[..., 1] < self.shape[1])
        v = self.top[np.clip(ij[..., 0], 0, self.shape[0] - 1), np.clip(ij[..., 1], 0, self.shape[1] - 1)]
        return np.where(ok, v, np.nan)

    def uv(self, pts: np.ndarray) -> np.ndarray:
        return np.stack([pts @ self.e1, pts @ self.e2], axis=-1)


#: Ring around the item's footprint where the rest of the frame shows the support (m).
SUPPORT_RING = 0.03
#: Obstacle points up to this far above the segment's lowest points count as its support (m).
SUPPORT_TOLERANCE = 0.005


def support_level(pts: np.ndarray, up: np.ndarray, floor_height: float | None, obstacles: Any = None) -> float:
    """Height (along ``up``) of the support under the segment.

    ``floor_height`` when given.  Otherwise the segment's lowest points (1st percentile), lowered to
    what the rest of the frame shows around the item: the median height of the ``obstacles`` within
    :data:`SUPPORT_RING` of the item's footprint (seen along ``up``) and no higher than
    :data:`SUPPORT_TOLERANCE` above the segment's lowest points.  A clean segment of a flat item holds
    its top only, and its lowest point is that top, not the floor it lies on; the tote floor or the
    item below, around it, is.  With fewer than 10 such points the segment's own level stands.

    Parameters
    ----------
    pts : (N, 3) float
        The item's segment.
    up : (3,) float
        Unit vector.
    floor_height : float or None
    obstacles : (M, 3) float or ObstacleIndex, optional
        The rest of the frame.
    """
    if floor_height is not None:
        return float(floor_height)
    low = float(np.percentile(dot3(pts, up), 1.0))
    if obstacles is None:
        return low
    cell = 0.005
    e1 = orthonormal_axis(up)
    e2 = np.cross(up, e1)

    def frame(q: np.ndarray) -> np.ndarray:  # (n, 3) in (e1, e2, up)
        return np.stack([dot3(q, e1), dot3(q, e2), dot3(q, up)], axis=-1)

    seg = frame(pts)
    lo, hi = seg[:, :2].min(axis=0) - SUPPORT_RING, seg[:, :2].max(axis=0) + SUPPORT_RING
    top = low + SUPPORT_TOLERANCE
    centres = getattr(obstacles, "centres", None)
    if centres is not None:  # an ObstacleIndex: its cells first, then the points of the cells that may count
        if not len(centres):
            return low
        c = frame(centres)
        r = obstacles.half_diagonal
        near = ((c[:, :2] >= lo - r) & (c[:, :2] <= hi + r)).all(axis=1) & (c[:, 2] <= top + r)
        idx = np.flatnonzero(near)
        _, rows = obstacles.expand(np.zeros(len(idx), dtype=np.intp), idx)
        obs = frame(obstacles.points[rows])
    else:
        obs = frame(np.asarray(obstacles, dtype=np.float64).reshape(-1, 3))
    obs = obs[((obs[:, :2] >= lo) & (obs[:, :2] <= hi)).all(axis=1) & (obs[:, 2] <= top)]
    if len(obs) < 10:
        return low
    # the footprint on a grid, grown by the ring (a disc): which obstacle points lie in it
    r = int(np.ceil(SUPPORT_RING / cell))
    ij = np.floor((seg[:, :2] - lo) / cell).astype(np.intp)
    shape = tuple(int(v) for v in np.floor((hi - lo) / cell).astype(np.intp) + 1)
    foot = np.zeros(shape, dtype=bool)
    foot[ij[:, 0], ij[:, 1]] = True
    di, dj = np.mgrid[-r:r + 1, -r:r + 1]
    foot = binary_dilation(foot, structure=di ** 2 + dj ** 2 <= r * r)
    oij = np.clip(np.floor((obs[:, :2] - lo) / cell).astype(np.intp), 0, np.array(shape) - 1)
    under = obs[foot[oij[:, 0], oij[:, 1]], 2]
    if len(under) < 10:
        return low
    return min(low, float(np.median(under)))


def estimate_mass(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), floor_height: float | None = None,
                  params: RobustParams | None = None) -> tuple[float, np.ndarray]:
    """Mass and centre of mass of an item from its observed segment.

    The visible surface is extruded down to the support along ``-up`` (a camera sees an item's top
    and sides, not what is under it).  The mass is the convex hull of that solid times
    ``params.density`` (the density is defined on convex-hull volumes), clipped to
    ``[min_mass, max_mass]``.  The centre of mass is that of the columns under the item's top map
    (5 mm cells, each from the support up to its highest point): unlike the hull's centroid it is not
    pulled towards a few stray points at the segment's border (mixed pixels at a tall item's edge),
    which the hull fills with volume.

    Returns
    -------
    mass : float
        kg.
    com : (3,) float
        Centre of mass in the cloud frame (m).
    """
    p = params or RobustParams()
    pts = as_points(points, name="points", min_points=1)
    u = check_up(up)
    base = support_level(pts, u, floor_height)
    top = TopMap(pts, u, max(p.voxel, 0.005))
    ci, cj = np.nonzero(np.isfinite(top.top))
    h = np.maximum(top.top[ci, cj] - base, 0.0)
    if h.sum() > 0:
        uv = top.lo + (np.stack([ci, cj], axis=-1) + 0.5) * top.cell
        w = h / h.sum()
        com = (w @ uv) @ np.stack([top.e1, top.e2]) + (base + 0.5 * (w @ h)) * u
    else:
        com = pts.mean(axis=0)
    if len(pts) > 2000:
        pts = pts[np.linspace(0, len(pts) - 1, 2000).astype(np.intp)]
    foot = pts - ((pts @ u) - base)[:, None] * u
    solid = np.concatenate([pts, foot])
    try:
        hull = ConvexHull(solid)
    except (QhullError, ValueError):
        return p.min_mass, com
    return float(np.clip(hull.volume * p.density, p.min_mass, p.max_mass)), com
