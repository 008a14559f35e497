"""The workspace containers: one tote/bin type shared by the planners, the simulator and the robot.

A :class:`Tote` is an open box: a floor and four vertical walls.  Its *frame* has its origin at the
centre of the inner floor, x along ``east``, y along north (``up x east``) and z along ``up``; in
that frame the inner volume is ``|x| <= sx/2, |y| <= sy/2, 0 <= z <= sz``.  The simulator's scene
world is the tote frame (``origin`` 0, ``east`` = x, up = z); a planner given a cloud in another
frame places the tote with ``origin`` and ``east`` and passes its ``up``.

References
----------
Thesis section 3.1.3 (stow mode, Fig. 3.8), section 4.1 (the ARC'17 tote and storage bin) and
section 6.2 (clutter); docs/scenes.md (dimensions and their sources).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import check_positive
from .errors import InvalidParameterError

__all__ = ["Tote", "ARC_TOTE", "ARC_BIN"]


def _vec3(name: str, value: Any, *, unit_norm: bool = False) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"Tote.{name} must be a 3-vector, got {value!r}") from None
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InvalidParameterError(f"Tote.{name} must be a finite 3-vector, got {value!r}")
    if unit_norm:
        n = float(np.linalg.norm(arr))
        if n < 1e-9:
            raise InvalidParameterError(f"Tote.{name} must be a non-zero 3-vector, got {value!r}")
        arr = arr / n
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Tote:
    """An open box container (tote or storage bin) and where it stands in the cloud frame.

    Parameters
    ----------
    inner_size : (3,) float
        Inner length along ``east``, inner width along north and wall height along up (m), > 0.
    wall_thickness, floor_thickness : float
        Thickness of the walls and of the floor (below the inner floor), m, > 0.
    name : str
        Label for reports.
    source : str
        Where the dimensions come from.
    origin : (3,) float
        Centre of the inner floor in the cloud frame (m).
    east : (3,) float
        Direction of the east wall (W3) from the centre; made unit here and perpendicular to
        ``up`` by :meth:`axes`.  North is ``up x east``; south (W1) and west (W4) are opposite.
    """

    inner_size: tuple[float, float, float] = (0.60, 0.39, 0.33)
    wall_thickness: float = 0.006
    floor_thickness: float = 0.006
    name: str = "tote"
    source: str = ""
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    east: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        size = _vec3("inner_size", self.inner_size)
        if min(size) <= 0:
            raise InvalidParameterError(f"Tote.inner_size must be three lengths > 0 m, got {self.inner_size!r}")
        object.__setattr__(self, "inner_size", size)
        object.__setattr__(self, "origin", _vec3("origin", self.origin))
        object.__setattr__(self, "east", _vec3("east", self.east, unit_norm=True))
        check_positive("Tote.wall_thickness", self.wall_thickness, "m")
        check_positive("Tote.floor_thickness", self.floor_thickness, "m")

    @property
    def size(self) -> tuple[float, float, float]:
        """The inner size (same as :attr:`inner_size`), m."""
        return self.inner_size

    def axes(self, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit east and north directions perpendicular to the unit ``up`` (3,), each (3,).

        Raises
        ------
        InvalidParameterError
            If ``east`` is parallel to ``up``.
        """
        u = np.asarray(up, dtype=np.float64)
        e = np.asarray(self.east) - np.dot(self.east, u) * u
        n = np.linalg.norm(e)
        if n < 1e-6:
            raise InvalidParameterError(f"Tote.east {self.east} is parallel to up {tuple(u)}")
        e = e / n
        return e, np.cross(u, e)

    def floor_height(self, up: np.ndarray) -> float:
        """Height of the inner floor along the unit ``up`` in the cloud frame (m)."""
        return float(np.asarray(self.origin) @ up)

    def heights(self, points: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Height of ``(N, 3)`` points above the inner floor along the unit ``up`` (m), (N,)."""
        return (points - np.asarray(self.origin)) @ up

    def inside(self, points: np.ndarray, up: np.ndarray, *, floor_margin: float = 0.0,
               wall_margin: float = 0.0) -> np.ndarray:
        """``(N,)`` bool: finite points above the floor by ``floor_margin`` and inside the walls.

        Parameters
        ----------
        points : (N, 3) float
            Cloud-frame points (m); non-finite rows are never inside.
        up : (3,) float
            Unit direction against gravity.
        floor_margin : float
            Points at most this high above the floor are floor (m).
        wall_margin : float
            Points within this distance of a wall's inner face are wall (m).  No height limit: a
            heap above the rim is inside.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        finite = np.isfinite(p).all(axis=1)
        q = np.where(finite[:, None], p, 0.0) - np.asarray(self.origin)
        east, north = self.axes(up)
        sx, sy, _ = self.inner_size
        return (
            finite
            & (q @ up > floor_margin)
            & (np.abs(q @ east) < sx / 2 - wall_margin)
            & (np.abs(q @ north) < sy / 2 - wall_margin)
        )

    @property
    def inner_bounds(self) -> np.ndarray:
        """``(2, 3)`` min and max corner of the inner volume in the tote frame (m)."""
        sx, sy, sz = self.inner_size
        return np.array([[-sx / 2, -sy / 2, 0.0], [sx / 2, sy / 2, sz]])

    def contains(self, points: np.ndarray, *, margin: float = 0.0) -> np.ndarray:
        """``(N,)`` bool: tote-frame points inside the inner volume shrunk by ``margin`` (m) on the sides."""
        p = np.asarray(points, float).reshape(-1, 3)
        lo, hi = self.inner_bounds
        lo = lo + np.array([margin, margin, -1e-9])
        hi = hi - np.array([margin, margin, 0.0])
        return np.all((p >= lo) & (p <= hi), axis=1)

    def meshes(self) -> Any:
        """Floor and four walls as one ``trimesh.Trimesh`` in the tote frame (five closed boxes).

        Needs the optional ``trimesh`` package (the simulation extra).
        """
        import trimesh

        sx, sy, sz = self.inner_size
        t, tf = self.wall_thickness, self.floor_thickness
        ox, oy = sx + 2 * t, sy + 2 * t
        parts = [
            ((ox, oy, tf), (0.0, 0.0, -tf / 2)),
            ((t, oy, sz), (-(sx + t) / 2, 0.0, sz / 2)),
            ((t, oy, sz), ((sx + t) / 2, 0.0, sz / 2)),
            ((sx, t, sz), (0.0, -(sy + t) / 2, sz / 2)),
            ((sx, t, sz), (0.0, (sy + t) / 2, sz / 2)),
        ]
        boxes = []
        for extents, centre in parts:
            box = trimesh.creation.box(extents=extents)
            box.apply_translation(centre)
            boxes.append(box)
        mesh = trimesh.util.concatenate(boxes)
        mesh.metadata["name"] = self.name
        return mesh


#: The ARC'17 Amazon tote (documented judgement, see docs/scenes.md), its floor at the origin.
ARC_TOTE = Tote(
    inner_size=(0.60, 0.39, 0.33),
    wall_thickness=0.006,
    floor_thickness=0.006,
    name="arc2017_tote",
    source="ARC'17 Amazon tote, about 0.60 x 0.39 x 0.33 m inner (documented judgement; walls taken vertical)",
)

#: The storage bin of the MIT-Princeton SR300 capture (measured from its empty-bin depth image).
ARC_BIN = Tote(
    inner_size=(0.62, 0.55, 0.23),
    wall_thickness=0.01,
    floor_thickness=0.01,
    name="arc2017_bin",
    source=(
        "floor extent and wall height measured from shared/data/rgbd/arc2017_princeton_bin "
        "(background-0.depth.png back-projected with the given K and pose), rounded"
    ),
)
