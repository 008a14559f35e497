"""Geometric models for sample consensus: plane, cylinder, sphere and line.

Every model follows one small plug-in protocol (the scikit-image ``ransac`` idea, batched):

``min_samples``
    Size of a minimal sample.
``needs_normals``
    True when :meth:`estimate` needs the normals of the sample (the cylinder).
``estimate(sample_points, sample_normals=None)``
    From one ``(s, 3)`` sample: a parameter dataclass, or None for a degenerate sample.
    From an ``(H, s, 3)`` tensor of H samples: ``(params (H, k), valid (H,))``, all H
    hypotheses at once (rows where ``valid`` is False are degenerate or violate a constraint).
``residuals(params, points, normals=None)``
    ``(N,)`` residuals of one model (a dataclass or a ``(k,)`` array), or ``(H, N)`` for an
    ``(H, k)`` stack of hypotheses, computed with matrix products over all points.
``refit(points, normals=None, init=None)``
    Least-squares model of the inliers (PCA for plane and line, nonlinear least squares for the
    cylinder and the sphere), or None when the inliers do not determine one.
``is_degenerate(sample, sample_normals=None)``
    True for minimal samples that define no model (collinear, coincident, parallel normals).
``from_array(array)``
    Rebuild the parameter dataclass from its ``as_array()`` form.

A user model needs only ``min_samples``, ``estimate`` and ``residuals`` (with one sample and one
model at a time); :func:`graspkit.cloud.sac.fit` adapts it.  Subclassing :class:`SACModel` and
writing the two batched kernels ``_estimate_batch`` and ``_residuals_batch`` gets the rest.

Sign conventions: a plane normal, a cylinder axis and a line direction are defined up to sign;
compare them with ``abs(dot)``.  :meth:`PlaneParams.oriented_towards` picks a side.

References
----------
Thesis section 3.1.3 (CNA extracts a plane or a cylinder with PCL's sample consensus);
PCL ``SampleConsensusModelPlane``, ``...NormalPlane``, ``...Cylinder``, ``...Sphere``, ``...Line``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError, UnknownMethodError
from ..transforms import orthonormal_axis

__all__ = [
    "PlaneParams",
    "CylinderParams",
    "SphereParams",
    "LineParams",
    "SACModel",
    "PlaneModel",
    "CylinderModel",
    "SphereModel",
    "LineModel",
    "MODELS",
    "make_model",
    "PreparedPoints",
    "DEFAULT_EPS_ANGLE",
]

#: Default maximum axis deviation (radians) when an ``axis`` constraint is given without
#: ``eps_angle`` or ``angle_range``.
DEFAULT_EPS_ANGLE = float(np.deg2rad(5.0))

# Relative tolerance under which a minimal sample is degenerate (sine of the angle between the
# spanning vectors, or the relative volume of a tetrahedron).
_DEGENERATE_RTOL = 1e-6
# Absolute length (metres) under which two sample points are the same point.
_COINCIDENT_ATOL = 1e-12
# Fewest points the cylinder refit hands to least squares; above _REFIT_MAX_POINTS it subsamples.
_REFIT_MAX_POINTS = 20000


# ----------------------------------------------------------------------------------------------
# parameter dataclasses
# ----------------------------------------------------------------------------------------------
def _vec3(v: Any, name: str) -> np.ndarray:
    arr = np.asarray(v, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InvalidParameterError(f"{name} must be a finite 3-vector, got {v!r}")
    return arr


def _unit3(v: Any, name: str) -> np.ndarray:
    arr = _vec3(v, name)
    norm = np.linalg.norm(arr)
    if norm < 1e-12:
        raise InvalidParameterError(f"{name} must be non-zero, got {v!r}")
    return arr / norm


@dataclass(frozen=True, eq=False)
class PlaneParams:
    """Plane ``normal . p + d = 0``.

    Parameters
    ----------
    normal : (3,) float
        Unit normal (sign arbitrary unless oriented with :meth:`oriented_towards`).
    d : float
        Offset in metres: the signed distance of the origin is ``d``.
    """

    normal: np.ndarray
    d: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "normal", _unit3(self.normal, "normal"))
        object.__setattr__(self, "d", float(self.d))

    @property
    def point(self) -> np.ndarray:
        """``(3,)`` the point of the plane closest to the origin, ``-d * normal``."""
        return -self.d * self.normal

    def as_array(self) -> np.ndarray:
        """``(4,)`` ``[nx, ny, nz, d]``."""
        return np.concatenate([self.normal, [self.d]])

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """``(N,)`` signed distances (metres) of ``(N, 3)`` points, positive on the normal's side."""
        return np.asarray(points, dtype=np.float64) @ self.normal + self.d

    def oriented_towards(self, point: Sequence[float]) -> "PlaneParams":
        """The same plane with the normal flipped, if needed, to point at ``point`` (e.g. the viewpoint)."""
        side = float(self.signed_distance(np.asarray(point, float).reshape(1, 3))[0])
        return self if side >= 0 else PlaneParams(-self.normal, -self.d)

    def __repr__(self) -> str:
        n = np.array2string(self.normal, precision=4)
        return f"PlaneParams(normal={n}, d={self.d:.4f})"


@dataclass(frozen=True, eq=False)
class CylinderParams:
    """Infinite cylinder: an axis line and a radius.

    Parameters
    ----------
    point_on_axis : (3,) float
        A point of the axis, metres (after a refit: the projection of the inliers' centroid).
    axis : (3,) float
        Unit axis direction (sign arbitrary).
    radius : float
        Radius in metres.
    """

    point_on_axis: np.ndarray
    axis: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "point_on_axis", _vec3(self.point_on_axis, "point_on_axis"))
        object.__setattr__(self, "axis", _unit3(self.axis, "axis"))
        object.__setattr__(self, "radius", float(self.radius))

    def as_array(self) -> np.ndarray:
        """``(7,)`` ``[px, py, pz, ax, ay, az, radius]``."""
        return np.concatenate([self.point_on_axis, self.axis, [self.radius]])

    def __repr__(self) -> str:
        p = np.array2string(self.point_on_axis, precision=4)
        a = np.array2string(self.axis, precision=4)
        return f"CylinderParams(point_on_axis={p}, axis={a}, radius={self.radius:.4f})"


@dataclass(frozen=True, eq=False)
class SphereParams:
    """Sphere: ``center (3,)`` and ``radius``, metres."""

    center: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, "center"))
        object.__setattr__(self, "radius", float(self.radius))

    def as_array(self) -> np.ndarray:
        """``(4,)`` ``[cx, cy, cz, radius]``."""
        return np.concatenate([self.center, [self.radius]])

    def __repr__(self) -> str:
        return f"SphereParams(center={np.array2string(self.center, precision=4)}, radius={self.radius:.4f})"


@dataclass(frozen=True, eq=False)
class LineParams:
    """Infinite line: ``point (3,)`` and unit ``direction (3,)`` (sign arbitrary)."""

    point: np.ndarray
    direction: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _vec3(self.point, "point"))
        object.__setattr__(self, "direction", _unit3(self.direction, "direction"))

    def as_array(self) -> np.ndarray:
        """``(6,)`` ``[px, py, pz, dx, dy, dz]``."""
        return np.concatenate([self.point, self.direction])

    def __repr__(self) -> str:
        p = np.array2string(self.point, precision=4)
        d = np.array2string(self.direction, precision=4)
        return f"LineParams(point={p}, direction={d})"


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------
def _mean_rows(pts: np.ndarray) -> np.ndarray:
    """``(3,)`` mean of ``(N, 3)`` points (a matrix-vector product: ``pts.mean(axis=0)`` runs a
    length-3 inner loop per row and is many times slower)."""
    return np.ones(len(pts)) @ pts / len(pts)


def _rows_normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalise the last axis; returns (unit vectors, norms).  Zero rows stay zero."""
    norm = np.linalg.norm(v, axis=-1)
    safe = np.where(norm > 0, norm, 1.0)
    return v / safe[..., None], norm


def _abs_angle(cos: np.ndarray) -> np.ndarray:
    """Angle in ``[0, pi/2]`` between two undirected lines given the cosine of their angle."""
    return np.arccos(np.clip(np.abs(cos), 0.0, 1.0))


def _orthonormal_basis(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``u, v`` with ``(u, v, a)`` orthonormal, for a unit ``(3,)`` vector."""
    u = orthonormal_axis(a)
    return u, np.cross(a, u)


def _check_normals_weight(w: float) -> float:
    w = float(w)
    if not 0.0 <= w <= 1.0:
        raise InvalidParameterError(f"normal_distance_weight must be in [0, 1], got {w}")
    return w


def _check_radius_limits(limits: Sequence[float]) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in limits)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"radius_limits must be (min, max) in metres, got {limits!r}") from None
    if not (lo >= 0.0 and hi > lo) or np.isnan(lo) or np.isnan(hi):
        raise InvalidParameterError(f"radius_limits must satisfy 0 <= min < max, got {limits!r}")
    return lo, hi


class _AxisConstraint:
    """Allowed angle range ``[lo, hi]`` (radians, within ``[0, pi/2]``) of a direction to an axis."""

    def __init__(self, axis: Any, eps_angle: float | None, angle_range: Sequence[float] | None) -> None:
        self.axis: np.ndarray | None = None
        self.lo, self.hi = 0.0, np.pi / 2
        if axis is None:
            if eps_angle is not None or angle_range is not None:
                raise InvalidParameterError("eps_angle / angle_range need an axis=(x, y, z) to measure from")
            return
        self.axis = _unit3(axis, "axis")
        if eps_angle is not None and angle_range is not None:
            raise InvalidParameterError("give either eps_angle or angle_range, not both")
        if angle_range is not None:
            try:
                lo, hi = (float(x) for x in angle_range)
            except (TypeError, ValueError):
                raise InvalidParameterError(f"angle_range must be (min, max) radians, got {angle_range!r}") from None
            if not 0.0 <= lo <= hi <= np.pi / 2 + 1e-12:
                raise InvalidParameterError(f"angle_range must satisfy 0 <= min <= max <= pi/2, got {angle_range!r}")
            self.lo, self.hi = lo, hi
        else:
            eps = DEFAULT_EPS_ANGLE if eps_angle is None else float(eps_angle)
            if not 0.0 < eps <= np.pi / 2 + 1e-12:
                raise InvalidParameterError(f"eps_angle must be in (0, pi/2] radians, got {eps_angle!r}")
            self.hi = eps

    def ok(self, directions: np.ndarray) -> np.ndarray:
        """``(H,)`` bool for ``(H, 3)`` unit directions."""
        if self.axis is None:
            return np.ones(len(directions), dtype=bool)
        ang = _abs_angle(directions @ self.axis)
        return (ang >= self.lo - 1e-12) & (ang <= self.hi + 1e-12)

    def describe(self) -> dict[str, Any]:
        if self.axis is None:
            return {}
        return {"axis": self.axis.tolist(), "angle_range": (self.lo, self.hi)}


def _as_param_stack(params: Any, n_params: int) -> tuple[np.ndarray, bool]:
    """``(H, k)`` float array of hypotheses, and whether the input was a single model."""
    if hasattr(params, "as_array"):
        params = params.as_array()
    arr = np.asarray(params, dtype=np.float64)
    single = arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] != n_params:
        raise InvalidParameterError(f"model parameters must have shape ({n_params},) or (H, {n_params}), got {arr.shape}")
    return arr, single


class PreparedPoints:
    """Points (and normals) laid out once for many batched residual evaluations.

    Holds derived arrays (transposed / homogeneous coordinates, squared norms) and reusable
    ``(H, N)`` scratch buffers, so that scoring batch after batch allocates nothing: fresh
    multi-megabyte temporaries cost more in page faults than the matrix products themselves.

    Parameters
    ----------
    points : (N, 3) float64
    normals : (N, 3) float64 unit vectors, optional
    """

    def __init__(
        self, points: np.ndarray, normals: np.ndarray | None = None, *, pool: dict[str, np.ndarray] | None = None
    ) -> None:
        self.points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        self.normals = None if normals is None else np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
        self.n = len(self.points)
        self._cache: dict[str, np.ndarray] = {}
        self._scratch: dict[str, np.ndarray] = {} if pool is None else pool
        self._parent: PreparedPoints | None = None
        self._span = slice(0, self.n)

    def blocks(self, size: int) -> list["PreparedPoints"]:
        """Consecutive blocks of ``size`` rows: views into this object's arrays, one scratch pool."""
        pool: dict[str, np.ndarray] = {}
        out = []
        size = max(int(size), 1)
        for s in range(0, self.n, size):
            e = min(s + size, self.n)
            child = PreparedPoints.__new__(PreparedPoints)
            child.points = self.points[s:e]
            child.normals = None if self.normals is None else self.normals[s:e]
            child.n = e - s
            child._cache, child._scratch = {}, pool
            child._parent, child._span = self, slice(s, e)
            out.append(child)
        return out

    def __len__(self) -> int:
        return self.n

    def _derived(self, key: str, make: Any, columns: bool) -> np.ndarray:
        """A derived array, computed once on the root and sliced (rows, or columns of ``(k, N)``)."""
        arr = self._cache.get(key)
        if arr is None:
            if self._parent is not None:
                full = self._parent._derived(key, make, columns)
                arr = full[:, self._span] if columns else full[self._span]
            else:
                arr = make(self)
            self._cache[key] = arr
        return arr

    @property
    def T(self) -> np.ndarray:
        """``(3, N)`` transposed points (rows contiguous)."""
        return self._derived("T", lambda root: np.ascontiguousarray(root.points.T), True)

    @property
    def hom_T(self) -> np.ndarray:
        """``(4, N)`` homogeneous transposed points ``[x; y; z; 1]``."""

        def make(root: PreparedPoints) -> np.ndarray:
            h = np.ones((4, root.n))
            h[:3] = root.points.T
            return h

        return self._derived("hom_T", make, True)

    @property
    def sq_norms(self) -> np.ndarray:
        """``(N,)`` squared norms of the points."""
        return self._derived("pp", lambda root: np.einsum("ij,ij->i", root.points, root.points), False)

    @property
    def normals_T(self) -> np.ndarray:
        """``(3, N)`` transposed normals."""
        assert self.normals is not None
        return self._derived("nT", lambda root: np.ascontiguousarray(root.normals.T), True)

    @property
    def normal_dot_point(self) -> np.ndarray:
        """``(N,)`` ``n_i . p_i``."""
        assert self.normals is not None
        return self._derived("np", lambda root: np.einsum("ij,ij->i", root.normals, root.points), False)

    def scratch(self, name: str, h: int, dtype: Any = np.float64) -> np.ndarray:
        """A reusable C-contiguous ``(h, N)`` buffer (contents undefined), from the shared pool."""
        size = h * self.n
        buf = self._scratch.get(name)
        if buf is None or buf.size < size or buf.dtype != np.dtype(dtype):
            buf = np.empty(size, dtype=dtype)
            self._scratch[name] = buf
        return buf[:size].reshape(h, self.n)


def _out(prep: "PreparedPoints", out: np.ndarray | None, h: int) -> np.ndarray:
    return np.empty((h, prep.n)) if out is None else out


def _weighted_angle(res: np.ndarray, cos: np.ndarray, w: float) -> np.ndarray:
    """In place: ``res = w * arccos(|cos|) + (1 - w) * res``; ``cos`` is overwritten."""
    np.abs(cos, out=cos)
    np.minimum(cos, 1.0, out=cos)
    np.arccos(cos, out=cos)
    cos *= w
    res *= 1.0 - w
    res += cos
    return res


# ----------------------------------------------------------------------------------------------
# base class
# ----------------------------------------------------------------------------------------------
class SACModel:
    """Base of the built-in models: batched estimate / residuals, single-sample conveniences.

    Subclasses set ``name``, ``min_samples``, ``n_params`` and ``params_class`` and implement
    ``_estimate_batch(P (H, s, 3), N (H, s, 3) | None) -> (params (H, k), valid (H,))``,
    ``_residuals_batch(params (H, k), prep: PreparedPoints, out: (H, N) buffer | None) -> (H, N)``
    (writing into ``out`` when given) and
    ``refit``.
    """

    name = "model"
    min_samples = 1
    n_params = 1
    needs_normals = False
    params_class: type = object

    # -- protocol ------------------------------------------------------------------------------
    def estimate(self, sample_points: np.ndarray, sample_normals: np.ndarray | None = None) -> Any:
        """Model(s) through minimal sample(s).

        Parameters
        ----------
        sample_points : (s, 3) or (H, s, 3) float
            One minimal sample, or H of them.
        sample_normals : same shape, optional
            Their unit normals (required when ``needs_normals``).

        Returns
        -------
        params dataclass or None
            For one sample (None when degenerate or outside the constraints).
        (params (H, k) float, valid (H,) bool)
            For a batch of samples.
        """
        P = np.asarray(sample_points, dtype=np.float64)
        single = P.ndim == 2
        if single:
            P = P[None]
        if P.ndim != 3 or P.shape[1] != self.min_samples or P.shape[2] != 3:
            raise InvalidParameterError(
                f"{self.name} samples must have shape ({self.min_samples}, 3) or (H, {self.min_samples}, 3), "
                f"got {np.shape(sample_points)}"
            )
        Nm = None
        if sample_normals is not None:
            Nm = np.asarray(sample_normals, dtype=np.float64).reshape(P.shape)
            Nm = _rows_normalize(Nm)[0]
        elif self.needs_normals:
            raise InvalidParameterError(f"the {self.name} model needs the normals of its sample points")
        with np.errstate(invalid="ignore", divide="ignore"):
            params, valid = self._estimate_batch(P, Nm)
        valid = valid & np.isfinite(params).all(axis=1)
        if single:
            return self.from_array(params[0]) if valid[0] else None
        return params, valid

    def residuals(self, params: Any, points: np.ndarray, normals: np.ndarray | None = None) -> np.ndarray:
        """Residuals (metres, or the weighted mix with the normal angle) of points to model(s).

        Parameters
        ----------
        params : dataclass, (k,) or (H, k) float
            One model or a stack of H hypotheses.
        points : (N, 3) float
        normals : (N, 3) float, optional
            Used by models with a ``normal_distance_weight > 0``.

        Returns
        -------
        (N,) or (H, N) float
            Non-negative residuals.
        """
        arr, single = _as_param_stack(params, self.n_params)
        prep = points if isinstance(points, PreparedPoints) else PreparedPoints(np.asarray(points, np.float64).reshape(-1, 3), normals)
        res = self._residuals_batch(arr, prep, None)
        return res[0] if single else res

    def is_degenerate(self, sample: np.ndarray, sample_normals: np.ndarray | None = None) -> Any:
        """True (or ``(H,)`` bool) for minimal samples that define no valid model."""
        P = np.asarray(sample, dtype=np.float64)
        if P.ndim == 2:
            return self.estimate(P, sample_normals) is None
        return ~self.estimate(P, sample_normals)[1]

    def from_array(self, array: Any) -> Any:
        """Parameter dataclass from its ``(k,)`` ``as_array()`` form."""
        raise InvalidParameterError(f"{type(self).__name__} has no parameter class")  # pragma: no cover

    def refit(self, points: np.ndarray, normals: np.ndarray | None = None, init: Any = None) -> Any:
        """Least-squares model of ``points`` (the inliers), or None."""
        return None  # pragma: no cover

    def describe(self) -> dict[str, Any]:
        """Name and settings, for reports."""
        return {"model": self.name}

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.describe().items() if k != "model")
        return f"{type(self).__name__}({opts})"

    # -- kernels (subclasses) ------------------------------------------------------------------
    def _estimate_batch(self, P: np.ndarray, Nm: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        raise InvalidParameterError(f"{type(self).__name__} does not implement _estimate_batch")  # pragma: no cover

    def _residuals_batch(self, arr: np.ndarray, prep: PreparedPoints, out: np.ndarray | None) -> np.ndarray:
        raise InvalidParameterError(f"{type(self).__name__} does not implement _residuals_batch")  # pragma: no cover


# ----------------------------------------------------------------------------------------------
# plane
# ----------------------------------------------------------------------------------------------
class PlaneModel(SACModel):
    """Plane from 3 points, or from 1 point and its normal.

    Parameters
    ----------
    from_normals : bool
        Minimal sample of one point with its normal instead of three points (needs normals).
    normal_distance_weight : float in [0, 1]
        Residual ``w * angle + (1 - w) * distance`` when normals are given (PCL
        ``SACMODEL_NORMAL_PLANE``); 0 = pure point-plane distance (metres).
    axis, eps_angle, angle_range
        Constrain the angle between the plane normal and ``axis``: at most ``eps_angle``
        (radians, a plane perpendicular to the axis, PCL ``SACMODEL_PERPENDICULAR_PLANE``), or
        within ``angle_range=(min, max)``; ``(pi/2 - eps, pi/2)`` gives a plane parallel to it.

    References
    ----------
    Thesis section 3.1.3 (plane extraction for flat items such as books).
    """

    name = "plane"
    n_params = 4
    params_class = PlaneParams

    def __init__(
        self,
        *,
        from_normals: bool = False,
        normal_distance_weight: float = 0.0,
        axis: Any = None,
        eps_angle: float | None = None,
        angle_range: Sequence[float] | None = None,
    ) -> None:
        self.from_normals = bool(from_normals)
        self.min_samples = 1 if self.from_normals else 3
        self.needs_normals = self.from_normals
        self.normal_distance_weight = _check_normals_weight(normal_distance_weight)
        self.constraint = _AxisConstraint(axis, eps_angle, angle_range)

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"model": self.name}
        if self.from_normals:
            out["from_normals"] = True
        if self.normal_distance_weight:
            out["normal_distance_weight"] = self.normal_distance_weight
        out.update(self.constraint.describe())
        return out

    def from_array(self, array: Any) -> PlaneParams:
        a = np.asarray(array, dtype=np.float64).reshape(4)
        return PlaneParams(a[:3], a[3])

    def _estimate_batch(self, P: np.ndarray, Nm: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        a = P[:, 0]
        if self.from_normals:
            assert Nm is not None
            n, norm = _rows_normalize(Nm[:, 0])
            valid = norm > 0.5
        else:
            u, v = P[:, 1] - a, P[:, 2] - a
            cross = np.cross(u, v)
            n, norm = _rows_normalize(cross)
            scale = np.einsum("ij,ij->i", u, u) + np.einsum("ij,ij->i", v, v)
            valid = (norm > _DEGENERATE_RTOL * scale) & (scale > _COINCIDENT_ATOL**2)
        d = -np.einsum("ij,ij->i", n, a)
        valid &= self.constraint.ok(n)
        return np.column_stack([n, d]), valid

    def _residuals_batch(self, arr: np.ndarray, prep: PreparedPoints, out: np.ndarray | None) -> np.ndarray:
        res = _out(prep, out, len(arr))
        np.matmul(arr, prep.hom_T, out=res)  # (H, 4) @ (4, N): signed distances
        np.abs(res, out=res)
        w = self.normal_distance_weight
        if w > 0 and prep.normals is not None:
            cos = prep.scratch("plane_cos", len(arr))
            np.matmul(arr[:, :3], prep.normals_T, out=cos)
            _weighted_angle(res, cos, w)
        return res

    def refit(self, points: np.ndarray, normals: np.ndarray | None = None, init: Any = None) -> PlaneParams | None:
        """Total least-squares plane (PCA: the eigenvector of the smallest covariance eigenvalue)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) < 3:
            return None
        c = _mean_rows(pts)
        X = pts - c
        evals, evecs = np.linalg.eigh(X.T @ X)
        if evals[2] <= 0 or evals[1] <= _DEGENERATE_RTOL**2 * evals[2]:
            return None  # collinear or coincident inliers
        n = evecs[:, 0]
        if init is not None:
            n0 = np.asarray(init.as_array() if hasattr(init, "as_array") else init, float)[:3]
            if n @ n0 < 0:
                n = -n
        if not self.constraint.ok(n[None])[0]:
            return None
        return PlaneParams(n, -float(n @ c))


# ----------------------------------------------------------------------------------------------
# cylinder
# ----------------------------------------------------------------------------------------------
class CylinderModel(SACModel):
    """Cylinder from 2 points and their normals (PCL ``SACMODEL_CYLINDER``).

    The axis is the cross product of the two normals, the centre is where the two normal lines
    meet in the plane across the axis, and the radius is the mean distance of the two points to
    the axis.  The residual is ``w * angle + (1 - w) * | dist_to_axis - radius |``, ``angle`` being
    the angle (radians, in ``[0, pi/2]``) between a point's normal and the radial direction.

    Parameters
    ----------
    normal_distance_weight : float in [0, 1]
        ``w`` above (PCL ``setNormalDistanceWeight``), 0.1 by default.
    radius_limits : (min, max) metres
        Hypotheses (and refits) with a radius outside are rejected.
    axis, eps_angle, angle_range
        Constrain the angle between the cylinder axis and ``axis`` (radians): at most
        ``eps_angle``, or within ``angle_range=(min, max)``.
    min_normal_angle : float
        Two sample normals closer than this angle (radians) to parallel are degenerate.

    References
    ----------
    Thesis section 3.1.3 (cylinder extraction, e.g. the tennis-ball container).
    """

    name = "cylinder"
    min_samples = 2
    n_params = 7
    needs_normals = True
    params_class = CylinderParams

    def __init__(
        self,
        *,
        normal_distance_weight: float = 0.1,
        radius_limits: Sequence[float] = (0.0, np.inf),
        axis: Any = None,
        eps_angle: float | None = None,
        angle_range: Sequence[float] | None = None,
        min_normal_angle: float = 1e-3,
    ) -> None:
        self.normal_distance_weight = _check_normals_weight(normal_distance_weight)
        self.radius_limits = _check_radius_limits(radius_limits)
        self.constraint = _AxisConstraint(axis, eps_angle, angle_range)
        if not 0.0 < float(min_normal_angle) < np.pi / 2:
            raise InvalidParameterError(f"min_normal_angle must be in (0, pi/2) radians, got {min_normal_angle}")
        self.min_normal_angle = float(min_normal_angle)

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"model": self.name, "normal_distance_weight": self.normal_distance_weight}
        if self.radius_limits != (0.0, np.inf):
            out["radius_limits"] = self.radius_limits
        out.update(self.constraint.describe())
        return out

    def from_array(self, array: Any) -> CylinderParams:
        a = np.asarray(array, dtype=np.float64).reshape(7)
        return CylinderParams(a[:3], a[3:6], a[6])

    def _radius_ok(self, r: np.ndarray) -> np.ndarray:
        lo, hi = self.radius_limits
        return (r > 0) & (r >= lo) & (r <= hi)

    def _estimate_batch(self, P: np.ndarray, Nm: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        assert Nm is not None
        p1, p2 = P[:, 0], P[:, 1]
        n1, n2 = Nm[:, 0], Nm[:, 1]
        axis, sin = _rows_normalize(np.cross(n1, n2))
        valid = sin > np.sin(self.min_normal_angle)
        # closest points of the two normal lines p1 + s n1 and p2 + t n2
        w0 = p1 - p2
        b = np.einsum("ij,ij->i", n1, n2)
        d = np.einsum("ij,ij->i", n1, w0)
        e = np.einsum("ij,ij->i", n2, w0)
        denom = np.where(valid, 1.0 - b * b, 1.0)
        s = (b * e - d) / denom
        t = (e - b * d) / denom
        center = 0.5 * (p1 + s[:, None] * n1 + p2 + t[:, None] * n2)
        r1 = np.linalg.norm(np.cross(p1 - center, axis), axis=1)
        r2 = np.linalg.norm(np.cross(p2 - center, axis), axis=1)
        radius = 0.5 * (r1 + r2)
        valid &= self._radius_ok(radius) & self.constraint.ok(axis)
        valid &= np.linalg.norm(w0, axis=1) > _COINCIDENT_ATOL
        return np.column_stack([center, axis, radius]), valid

    def _residuals_batch(self, arr: np.ndarray, prep: PreparedPoints, out: np.ndarray | None) -> np.ndarray:
        h = len(arr)
        c, a = arr[:, :3], arr[:, 3:6]
        axial = prep.scratch("cyl_axial", h)  # (p - c) . a
        np.matmul(a, prep.T, out=axial)
        axial -= np.einsum("ij,ij->i", c, a)[:, None]
        dist = _out(prep, out, h)  # |p - c|^2 - axial^2, then its square root
        np.matmul(c, prep.T, out=dist)
        dist *= -2.0
        dist += prep.sq_norms
        dist += np.einsum("ij,ij->i", c, c)[:, None]
        tmp = prep.scratch("cyl_tmp", h)
        np.multiply(axial, axial, out=tmp)
        dist -= tmp
        np.maximum(dist, 0.0, out=dist)
        np.sqrt(dist, out=dist)
        w = self.normal_distance_weight
        if w > 0 and prep.normals is not None:
            # cos = n . (p - c - axial a) / dist = (n.p - n.c - axial (n.a)) / dist
            np.matmul(c, prep.normals_T, out=tmp)
            np.subtract(prep.normal_dot_point, tmp, out=tmp)
            na = prep.scratch("cyl_na", h)
            np.matmul(a, prep.normals_T, out=na)
            na *= axial
            tmp -= na
            np.maximum(dist, 1e-300, out=na)
            tmp /= na
            dist -= arr[:, 6:7]
            np.abs(dist, out=dist)
            return _weighted_angle(dist, tmp, w)
        dist -= arr[:, 6:7]
        return np.abs(dist, out=dist)

    def refit(self, points: np.ndarray, normals: np.ndarray | None = None, init: Any = None) -> CylinderParams | None:
        """Nonlinear least squares on the point-to-surface distances, started from ``init``.

        The five free parameters are the axis tilt (two angles around ``init``'s axis), the axis
        offset across it (two) and the radius; :func:`scipy.optimize.least_squares`.  Needs ``init``.
        """
        from scipy.optimize import least_squares

        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if init is None or len(pts) < 6:
            return None
        a0 = np.asarray(init.as_array() if hasattr(init, "as_array") else init, float).reshape(7)
        axis0 = a0[3:6] / np.linalg.norm(a0[3:6])
        if len(pts) > _REFIT_MAX_POINTS:
            pts = pts[np.linspace(0, len(pts) - 1, _REFIT_MAX_POINTS).astype(np.intp)]
        centroid = _mean_rows(pts)
        c0 = a0[:3] + ((centroid - a0[:3]) @ axis0) * axis0  # move the axis point next to the data
        u, v = _orthonormal_basis(axis0)
        XT = np.ascontiguousarray((pts - c0).T)  # (3, n): fast products along the long axis

        def fun(x: np.ndarray) -> np.ndarray:
            a = axis0 + x[0] * u + x[1] * v
            a = a / np.linalg.norm(a)
            q = XT - (x[2] * u + x[3] * v)[:, None]
            along = a @ q
            d2 = np.einsum("ij,ij->j", q, q)
            d2 -= along * along
            return np.sqrt(np.maximum(d2, 0.0, out=d2), out=d2) - x[4]

        x0 = np.array([0.0, 0.0, 0.0, 0.0, a0[6]])
        try:
            sol = least_squares(fun, x0, method="lm", x_scale="jac", max_nfev=200)
        except (ValueError, np.linalg.LinAlgError):
            return None
        x = sol.x
        if not np.isfinite(x).all():
            return None
        a = axis0 + x[0] * u + x[1] * v
        a /= np.linalg.norm(a)
        c = c0 + x[2] * u + x[3] * v
        c = c + ((centroid - c) @ a) * a
        r = abs(float(x[4]))
        if not (self._radius_ok(np.array([r]))[0] and self.constraint.ok(a[None])[0]):
            return None
        if a @ axis0 < 0:
            a = -a
        return CylinderParams(c, a, r)


# ----------------------------------------------------------------------------------------------
# sphere
# ----------------------------------------------------------------------------------------------
class SphereModel(SACModel):
    """Sphere from 4 non-coplanar points.

    Parameters
    ----------
    normal_distance_weight : float in [0, 1]
        Residual ``w * angle + (1 - w) * | |p - c| - r |`` when normals are given, the angle being
        between the normal and the radial direction.
    radius_limits : (min, max) metres
    """

    name = "sphere"
    min_samples = 4
    n_params = 4
    params_class = SphereParams

    def __init__(self, *, normal_distance_weight: float = 0.0, radius_limits: Sequence[float] = (0.0, np.inf)) -> None:
        self.normal_distance_weight = _check_normals_weight(normal_distance_weight)
        self.radius_limits = _check_radius_limits(radius_limits)

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"model": self.name}
        if self.normal_distance_weight:
            out["normal_distance_weight"] = self.normal_distance_weight
        if self.radius_limits != (0.0, np.inf):
            out["radius_limits"] = self.radius_limits
        return out

    def from_array(self, array: Any) -> SphereParams:
        a = np.asarray(array, dtype=np.float64).reshape(4)
        return SphereParams(a[:3], a[3])

    def _radius_ok(self, r: np.ndarray) -> np.ndarray:
        lo, hi = self.radius_limits
        return (r > 0) & (r >= lo) & (r <= hi)

    def _estimate_batch(self, P: np.ndarray, Nm: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        p0 = P[:, 0]
        D = P[:, 1:] - p0[:, None]  # (H, 3, 3)
        # work relative to p0: |q|^2 = 2 c'.q for q = p_i - p0 and c' = c - p0
        rhs = 0.5 * np.einsum("hij,hij->hi", D, D)
        det = np.linalg.det(D)
        scale = np.prod(np.linalg.norm(D, axis=2), axis=1)
        valid = np.abs(det) > _DEGENERATE_RTOL * scale
        valid &= scale > _COINCIDENT_ATOL**3
        A = np.where(valid[:, None, None], D, np.eye(3))
        cprime = np.linalg.solve(A, rhs[..., None])[..., 0]
        center = p0 + cprime
        radius = np.linalg.norm(cprime, axis=1)
        valid &= self._radius_ok(radius)
        return np.column_stack([center, radius]), valid

    def _residuals_batch(self, arr: np.ndarray, prep: PreparedPoints, out: np.ndarray | None) -> np.ndarray:
        h = len(arr)
        c = arr[:, :3]
        dist = _out(prep, out, h)
        np.matmul(c, prep.T, out=dist)
        dist *= -2.0
        dist += prep.sq_norms
        dist += np.einsum("ij,ij->i", c, c)[:, None]
        np.maximum(dist, 0.0, out=dist)
        np.sqrt(dist, out=dist)
        w = self.normal_distance_weight
        if w > 0 and prep.normals is not None:
            cos = prep.scratch("sph_cos", h)  # n . (p - c) / |p - c|
            np.matmul(c, prep.normals_T, out=cos)
            np.subtract(prep.normal_dot_point, cos, out=cos)
            den = prep.scratch("sph_den", h)
            np.maximum(dist, 1e-300, out=den)
            cos /= den
            dist -= arr[:, 3:4]
            np.abs(dist, out=dist)
            return _weighted_angle(dist, cos, w)
        dist -= arr[:, 3:4]
        return np.abs(dist, out=dist)

    def refit(self, points: np.ndarray, normals: np.ndarray | None = None, init: Any = None) -> SphereParams | None:
        """Algebraic least-squares sphere, polished by geometric least squares."""
        from scipy.optimize import least_squares

        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) < 5:
            return None
        if len(pts) > _REFIT_MAX_POINTS:
            pts = pts[np.linspace(0, len(pts) - 1, _REFIT_MAX_POINTS).astype(np.intp)]
        m = _mean_rows(pts)
        X = pts - m
        A = np.column_stack([2.0 * X, np.ones(len(X))])
        sol, _, rank, _ = np.linalg.lstsq(A, np.einsum("ij,ij->i", X, X), rcond=None)
        if rank < 4:
            return None
        c = sol[:3]
        r = float(np.sqrt(max(sol[3] + c @ c, 0.0)))
        XT = np.ascontiguousarray(X.T)

        def fun(x: np.ndarray) -> np.ndarray:
            q = XT - x[:3, None]
            return np.sqrt(np.einsum("ij,ij->j", q, q)) - x[3]

        try:
            x = least_squares(fun, np.r_[c, r], method="lm", max_nfev=100).x
        except (ValueError, np.linalg.LinAlgError):
            return None
        r = abs(float(x[3]))
        if not (np.isfinite(x).all() and self._radius_ok(np.array([r]))[0]):
            return None
        return SphereParams(m + x[:3], r)


# ----------------------------------------------------------------------------------------------
# line
# ----------------------------------------------------------------------------------------------
class LineModel(SACModel):
    """Line from 2 distinct points; residual = distance to the line (metres).

    Parameters
    ----------
    axis, eps_angle, angle_range
        Constrain the angle between the line direction and ``axis`` (radians).
    """

    name = "line"
    min_samples = 2
    n_params = 6
    params_class = LineParams

    def __init__(self, *, axis: Any = None, eps_angle: float | None = None, angle_range: Sequence[float] | None = None) -> None:
        self.constraint = _AxisConstraint(axis, eps_angle, angle_range)

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"model": self.name}
        out.update(self.constraint.describe())
        return out

    def from_array(self, array: Any) -> LineParams:
        a = np.asarray(array, dtype=np.float64).reshape(6)
        return LineParams(a[:3], a[3:])

    def _estimate_batch(self, P: np.ndarray, Nm: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        direction, length = _rows_normalize(P[:, 1] - P[:, 0])
        valid = (length > _COINCIDENT_ATOL) & self.constraint.ok(direction)
        return np.column_stack([P[:, 0], direction]), valid

    def _residuals_batch(self, arr: np.ndarray, prep: PreparedPoints, out: np.ndarray | None) -> np.ndarray:
        h = len(arr)
        q, a = arr[:, :3], arr[:, 3:6]
        along = prep.scratch("line_along", h)
        np.matmul(a, prep.T, out=along)
        along -= np.einsum("ij,ij->i", q, a)[:, None]
        d2 = _out(prep, out, h)
        np.matmul(q, prep.T, out=d2)
        d2 *= -2.0
        d2 += prep.sq_norms
        d2 += np.einsum("ij,ij->i", q, q)[:, None]
        along *= along
        d2 -= along
        np.maximum(d2, 0.0, out=d2)
        return np.sqrt(d2, out=d2)

    def refit(self, points: np.ndarray, normals: np.ndarray | None = None, init: Any = None) -> LineParams | None:
        """Total least-squares line (PCA: the eigenvector of the largest covariance eigenvalue)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) < 2:
            return None
        c = _mean_rows(pts)
        X = pts - c
        evals, evecs = np.linalg.eigh(X.T @ X)
        if evals[2] <= 0:
            return None
        a = evecs[:, 2]
        if not self.constraint.ok(a[None])[0]:
            return None
        return LineParams(c, a)


#: Built-in models by name.
MODELS: dict[str, type[SACModel]] = {
    "plane": PlaneModel,
    "cylinder": CylinderModel,
    "sphere": SphereModel,
    "line": LineModel,
}


def make_model(name: str, **kwargs: Any) -> SACModel:
    """A built-in model by name (``"plane"``, ``"cylinder"``, ``"sphere"``, ``"line"``).

    Raises
    ------
    UnknownMethodError
        For another name; the message lists the valid ones.
    InvalidParameterError
        For options the model does not take.
    """
    key = str(name).lower()
    if key not in MODELS:
        raise UnknownMethodError(f"unknown sample-consensus model {name!r}; valid: {sorted(MODELS)}")
    try:
        return MODELS[key](**kwargs)
    except TypeError as exc:
        raise InvalidParameterError(f"bad option for the {key} model: {exc}") from None
