"""The :class:`Cloud` container and the one validator every point-taking function uses.

References
----------
Thesis section 3.1 (input clouds of the vision pipeline); DESIGN.md "Arrays".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..errors import EmptyCloudError, InvalidCloudError, UnitsWarning, warn_once

__all__ = ["Cloud", "as_points", "as_cloud", "PointsLike", "MM_WARN_THRESHOLD_M", "MAX_COORD_M"]

#: Coordinates whose magnitude exceeds this many metres are taken for millimetres (warn).
MM_WARN_THRESHOLD_M = 100.0
#: Finite-extent sanity bound: a coordinate whose magnitude exceeds this many metres (100 km)
#: is not a measurement of a workcell, and :func:`as_points` / :func:`as_cloud` refuse it.
MAX_COORD_M = 1e5

PointsLike = Any  # Cloud | (N, 3) array-like | Open3D PointCloud | trimesh PointCloud / Trimesh


@dataclass
class Cloud:
    """A point cloud: ``(N, 3)`` points plus named per-point fields.

    Parameters
    ----------
    points : (N, 3) float64
        Coordinates in metres.  An organized cloud stores its ``height x width`` grid
        row-major, with NaN where the sensor returned nothing.
    fields : dict of str to (N,) or (N, k) arrays
        Extra per-point fields (``"rgb"``, ``"normals"``, ``"curvature"``, ``"label"``...).
        ``"normals"`` is kept as one ``(N, 3)`` field.
    width, height : int
        Grid size.  ``height == 1`` means unorganized, and then ``width == N``.
    viewpoint : (7,) float
        PCD viewpoint ``tx ty tz qw qx qy qz`` (sensor pose), identity by default.
    """

    points: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    width: int = 0
    height: int = 1
    viewpoint: np.ndarray = field(default_factory=lambda: np.array([0, 0, 0, 1, 0, 0, 0], float))

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InvalidCloudError(f"Cloud.points must have shape (N, 3), got {pts.shape}")
        self.points = pts
        n = len(pts)
        if self.width == 0 and self.height == 1:
            self.width = n
        if self.width * self.height != n:
            raise InvalidCloudError(
                f"width x height = {self.width} x {self.height} does not match {n} points"
            )
        clean: dict[str, np.ndarray] = {}
        for name, arr in dict(self.fields).items():
            try:
                arr = np.asarray(arr)
            except ValueError as exc:  # a ragged list
                raise InvalidCloudError(f"field {name!r} is not a rectangular array: {exc}") from None
            if arr.shape[:1] != (n,):
                raise InvalidCloudError(
                    f"field {name!r} has {arr.shape[0] if arr.ndim else 0} rows, expected {n}"
                )
            clean[name] = arr
        self.fields = clean
        self.viewpoint = np.asarray(self.viewpoint, dtype=np.float64).reshape(7)

    # -- basic protocol ---------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.points)

    def __repr__(self) -> str:
        org = f"organized {self.width}x{self.height}" if self.is_organized else "unorganized"
        names = ", ".join(self.fields) or "no fields"
        return f"Cloud({len(self)} points, {org}, {names})"

    @property
    def is_organized(self) -> bool:
        """True for a ``height x width`` sensor grid (``height > 1``)."""
        return self.height > 1

    @property
    def normals(self) -> np.ndarray | None:
        """``(N, 3)`` normals if the cloud has them, else None."""
        return self.fields.get("normals")

    @property
    def finite_mask(self) -> np.ndarray:
        """``(N,)`` bool: rows whose three coordinates are finite."""
        return np.isfinite(self.points).all(axis=1)

    def field_names(self) -> list[str]:
        """Names of the extra fields, in storage order."""
        return list(self.fields)

    def select(self, index: np.ndarray) -> "Cloud":
        """A new unorganized cloud of the rows picked by a boolean mask or index array."""
        index = np.asarray(index)
        pts = self.points[index]
        return Cloud(pts, {k: v[index] for k, v in self.fields.items()}, viewpoint=self.viewpoint)

    def finite(self) -> "Cloud":
        """The unorganized cloud of the finite points only."""
        return self.select(self.finite_mask)

    def grid(self, name: str = "points") -> np.ndarray:
        """An organized cloud's points (or field) as a ``(height, width, ...)`` array."""
        arr = self.points if name == "points" else self.fields[name]
        return arr.reshape((self.height, self.width) + arr.shape[1:])

    def bounds(self) -> np.ndarray:
        """``(2, 3)`` min and max of the finite points."""
        fin = self.points[self.finite_mask]
        if len(fin) == 0:
            raise EmptyCloudError("the cloud has no finite points, so it has no bounds")
        return np.stack([fin.min(axis=0), fin.max(axis=0)])

    def with_fields(self, **fields: np.ndarray) -> "Cloud":
        """A copy with fields added or replaced."""
        merged = dict(self.fields)
        merged.update(fields)
        return Cloud(self.points, merged, self.width, self.height, self.viewpoint)

    @classmethod
    def from_any(cls, obj: PointsLike) -> "Cloud":
        """Wrap any accepted points-like object (see :func:`as_points`) as a Cloud."""
        return as_cloud(obj)


def _raw_array(obj: PointsLike) -> tuple[np.ndarray, Mapping[str, np.ndarray]]:
    """Return the raw coordinate array of a points-like object, and fields it carries."""
    if isinstance(obj, Cloud):
        return obj.points, obj.fields
    extra: dict[str, np.ndarray] = {}
    # trimesh.Trimesh / trimesh.PointCloud expose .vertices; Open3D exposes .points (a Vector3dVector).
    if hasattr(obj, "vertices") and not isinstance(obj, np.ndarray):
        return np.asarray(obj.vertices), extra
    if hasattr(obj, "points") and not isinstance(obj, (np.ndarray, list, tuple)):
        arr = np.asarray(obj.points)
        if hasattr(obj, "has_normals") and obj.has_normals():
            extra["normals"] = np.asarray(obj.normals, dtype=np.float64)
        return arr, extra
    return obj, extra


def as_points(
    points: PointsLike,
    *,
    name: str = "points",
    min_points: int = 1,
    drop_nonfinite: bool = True,
    warn_units: bool = True,
) -> np.ndarray:
    """Validate points-like input once and return a clean ``(N, 3)`` float64 array.

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D ``PointCloud`` or trimesh geometry
        Anything with coordinates in metres.
    name : str
        What the caller calls the argument, for error messages.
    min_points : int
        Fewest finite points the caller can work with.
    drop_nonfinite : bool
        Drop rows with NaN (the "no return" of organized clouds).  ``inf`` and coordinates
        beyond :data:`MAX_COORD_M` are always an error (the same for arrays and Clouds).
    warn_units : bool
        Warn with :class:`~graspkit.errors.UnitsWarning` when coordinates look like millimetres.

    Returns
    -------
    (M, 3) float64
        The finite points, ``M >= min_points``.

    Raises
    ------
    InvalidCloudError
        Wrong shape (with a transpose hint for ``(3, N)``), non-numeric dtype, ``inf``, or a
        coordinate whose magnitude exceeds :data:`MAX_COORD_M` (the message names the first bad row).
    EmptyCloudError
        Fewer than ``min_points`` finite points.
    """
    arr = _check_array(_raw_array(points)[0], name, min_points)
    finite = np.isfinite(arr).all(axis=1)
    if not finite.all():
        if not drop_nonfinite:
            first = int(np.flatnonzero(~finite)[0])
            raise InvalidCloudError(
                f"{name} has {int((~finite).sum())} point(s) with NaN coordinates (first: row {first})"
            )
        arr = arr[finite]
    if len(arr) < min_points:
        what = "no finite points" if len(arr) == 0 else f"only {len(arr)} finite point(s)"
        raise EmptyCloudError(f"{name} has {what}; at least {min_points} needed")
    if warn_units and len(arr) and np.abs(arr).max() > MM_WARN_THRESHOLD_M:
        warn_once(
            f"{name} has coordinates up to {np.abs(arr).max():.0f}: graspkit works in metres, "
            "these look like millimetres (divide by 1000)",
            UnitsWarning,
            stacklevel=2,
        )
    return np.ascontiguousarray(arr)


def _check_array(raw: Any, name: str, min_points: int = 1) -> np.ndarray:
    """Dtype, shape, ``inf`` and extent checks; returns float64 ``(N, 3)`` with NaN rows kept."""
    try:
        arr = np.asarray(raw)
    except Exception as exc:  # ragged lists and the like
        raise InvalidCloudError(f"{name} could not be read as an array: {exc}") from None
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise InvalidCloudError(f"{name} must be numeric, got dtype {arr.dtype}")
    if np.issubdtype(arr.dtype, np.complexfloating):
        raise InvalidCloudError(f"{name} must be real, got dtype {arr.dtype}")
    if arr.ndim == 1 and arr.shape == (3,):
        arr = arr[None, :]
    if arr.ndim == 2 and arr.shape[0] == 0:
        raise EmptyCloudError(f"{name} is empty: expected (N, 3) with N >= {min_points}, got {arr.shape}")
    if arr.ndim != 2 or arr.shape[1] != 3:
        hint = ""
        if arr.ndim == 2 and arr.shape[0] == 3:
            hint = " (it looks like (3, N): transpose it with points.T)"
        elif arr.ndim == 3 and arr.shape[-1] == 3:
            hint = " (an organized (H, W, 3) grid: reshape it to (-1, 3))"
        raise InvalidCloudError(f"{name} must have shape (N, 3), got {arr.shape}{hint}")
    arr = arr.astype(np.float64, copy=False)
    _check_extent(arr, name)
    return arr


def _check_extent(arr: np.ndarray, name: str) -> None:
    """Raise for ``inf`` or ``|coordinate| > MAX_COORD_M`` in float64 ``(N, 3)`` (NaN passes)."""
    if arr.size and max(-arr.min(), arr.max()) <= MAX_COORD_M:  # no allocation; NaN goes below
        return
    with np.errstate(invalid="ignore"):
        big = np.abs(arr) > MAX_COORD_M  # inf is big, NaN is not
    if not big.any():
        return
    rows = big.any(axis=1)
    first = int(np.flatnonzero(rows)[0])
    if np.isinf(arr).any():
        n_inf = int(np.isinf(arr).any(axis=1).sum())
        first = int(np.flatnonzero(np.isinf(arr).any(axis=1))[0])
        raise InvalidCloudError(
            f"{name} has {n_inf} point(s) with infinite coordinates (first: row {first}, "
            f"{arr[first].tolist()}); coordinates must be finite metres"
        )
    raise InvalidCloudError(
        f"{name} has {int(rows.sum())} point(s) beyond the sanity bound |coordinate| <= {MAX_COORD_M:g} m "
        f"(first: row {first}, {arr[first].tolist()})"
    )


def as_cloud(obj: PointsLike, *, name: str = "points") -> Cloud:
    """Return ``obj`` as a :class:`Cloud`, keeping its fields.

    The same finiteness policy as :func:`as_points`, whatever the input type: NaN rows are kept
    (they are the "no return" pixels of an organized grid and the consumers drop them), ``inf``
    and coordinates beyond :data:`MAX_COORD_M` raise.  A valid Cloud is returned as it is.

    Raises
    ------
    InvalidCloudError
        As :func:`as_points` (an empty array gives :class:`~graspkit.errors.EmptyCloudError`).
    """
    if isinstance(obj, Cloud):
        _check_extent(obj.points, name)
        return obj
    raw, extra = _raw_array(obj)
    return Cloud(_check_array(raw, name), dict(extra))
