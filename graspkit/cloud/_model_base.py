"""Sample-consensus model kit: parameter dataclasses, prepared points and the :class:`SACModel` base.

The plug-in protocol is described in :mod:`graspkit.cloud.models`; the built-in models are in
:mod:`graspkit.cloud._model_kinds`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ..transforms import orthonormal_axis


#: Default maximum axis deviation (radians) when an ``axis`` constraint is given without
#: ``eps_angle`` or ``angle_range``.
DEFAULT_EPS_ANGLE = float(np.deg2rad(5.0))

# Relative tolerance under which a minimal sample is degenerate (sine of the angle between the
# spanning vectors, or the relative volume of a tetrahedron).
_DEGENERATE_RTOL = 1e-6
# Absolute length (metres) under which two sample points are the same point.
_COINCIDENT_ATOL = 1e-12
#: Most points handed to a least-squares refit, kept by an even stride in input order
#: (:func:`even_subset`).  Two call sites, two values: ``"inliers"`` caps the inliers that
#: :func:`graspkit.cloud.sac.fit` passes to a model's ``refit``; ``"iterative"`` caps the points of
#: the nonlinear (Gauss-Newton) cylinder and sphere refits inside the model, whose every step
#: costs O(K).  The plane and line refits (one PCA) use the ``"inliers"`` cap only.
REFIT_MAX_POINTS = {"inliers": 50_000, "iterative": 20_000}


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
def even_subset(n: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` of ``n`` rows, evenly strided in input order.

    Parameters
    ----------
    n : int
        Number of rows.
    max_points : int
        Cap (>= 1).

    Returns
    -------
    (min(n, max_points),) intp
        ``arange(n)`` when ``n <= max_points``.
    """
    if n <= max_points:
        return np.arange(n, dtype=np.intp)
    return np.linspace(0, n - 1, max_points).astype(np.intp)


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
