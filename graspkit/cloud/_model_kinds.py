"""The built-in sample-consensus models: plane, cylinder, sphere and line (batched kernels)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ._model_base import (
    CylinderParams,
    LineParams,
    PlaneParams,
    PreparedPoints,
    REFIT_MAX_POINTS,
    SACModel,
    SphereParams,
    _AxisConstraint,
    _COINCIDENT_ATOL,
    _DEGENERATE_RTOL,
    _check_normals_weight,
    _check_radius_limits,
    _mean_rows,
    _orthonormal_basis,
    _out,
    _rows_normalize,
    _weighted_angle,
    even_subset,
)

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
        if len(pts) > REFIT_MAX_POINTS["iterative"]:
            pts = pts[even_subset(len(pts), REFIT_MAX_POINTS["iterative"])]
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
        if len(pts) > REFIT_MAX_POINTS["iterative"]:
            pts = pts[even_subset(len(pts), REFIT_MAX_POINTS["iterative"])]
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
