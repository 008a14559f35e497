"""Local reference frames from a Taubin quadric fit around each sample.

For every sample point a quadric ``f(q) = c . phi(q)``, with
``phi = (x^2, y^2, z^2, xy, xz, yz, x, y, z, 1)``, is fitted to the neighbours within a radius by
Taubin's method: minimise ``c^T M c / c^T N c`` with ``M = sum phi phi^T`` and
``N = sum J^T J`` (``J`` the gradient of ``phi``), a generalised eigenproblem.  The constant term
is eliminated in closed form (Schur complement), ``N`` is whitened by its Cholesky factor, and
the smallest eigenvector of the whitened matrix is the fit.  All samples are solved at once with
batched ``cholesky`` / ``inv`` / ``eigh``: no Python loop per sample.

At the sample, the quadric's gradient gives the surface normal and its Hessian restricted to the
tangent plane gives the principal curvatures; the *curvature axis* is the principal direction of
least curvature (along a cylinder), and the binormal completes a right-handed frame
``(normal, axis, binormal = normal x axis)``.

References
----------
Thesis section 3.1.2 (cutting plane orthogonal to the minimum principal curvature, quadric
fitted by Taubin's method), Fig. 3.5b; G. Taubin, "Estimation of planar curves, surfaces and
nonplanar space curves defined by implicit equations", IEEE TPAMI 13(11), 1991.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..cloud.types import PointsLike, as_points
from ..errors import InvalidParameterError
from ..transforms import orthonormal_axis
from .params import FrameParams

__all__ = ["LocalFrames", "taubin_frames", "fit_quadrics"]


@dataclass
class LocalFrames:
    """Local frames of ``S`` samples.

    Attributes
    ----------
    points : (S, 3) float
        Sample positions (m).
    normals : (S, 3) float
        Unit surface normals, oriented towards the reference (viewpoint or reference normals).
    axes : (S, 3) float
        Unit curvature axes (direction of minimum principal curvature), orthogonal to the normal.
    binormals : (S, 3) float
        ``normals x axes``.
    curvatures : (S, 2) float
        Principal curvatures (1/m) along ``axes`` and ``binormals`` (magnitudes: minimum first).
    valid : (S,) bool
        Enough neighbours and a finite, non-degenerate fit.
    """

    points: np.ndarray
    normals: np.ndarray
    axes: np.ndarray
    binormals: np.ndarray
    curvatures: np.ndarray
    valid: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    def take(self, index: np.ndarray) -> "LocalFrames":
        """Subset by index or mask."""
        return LocalFrames(self.points[index], self.normals[index], self.axes[index], self.binormals[index],
                           self.curvatures[index], self.valid[index])


_QUAD = np.arange(6)
#: Ridge weight of the quadratic coefficients, per neighbour (coordinates scaled to the radius).
_RIDGE = 1e-4


def _design(q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Taubin's ``M`` and ``N`` (S, 10, 10) of local coordinates ``q`` (S, k, 3) with weights ``w`` (S, k)."""
    x, y, z = q[..., 0], q[..., 1], q[..., 2]
    one = np.ones_like(x)
    zero = np.zeros_like(x)
    phi = np.stack([x * x, y * y, z * z, x * y, x * z, y * z, x, y, z, one], axis=-1) * w[..., None]
    m = np.matmul(np.swapaxes(phi, 1, 2), phi)
    gx = np.stack([2 * x, zero, zero, y, z, zero, one, zero, zero, zero], axis=-1)
    gy = np.stack([zero, 2 * y, zero, x, zero, z, zero, one, zero, zero], axis=-1)
    gz = np.stack([zero, zero, 2 * z, zero, x, y, zero, zero, one, zero], axis=-1)
    g = (np.stack([gx, gy, gz], axis=2) * w[..., None, None]).reshape(len(q), -1, 10)  # (S, 3k, 10)
    n = np.matmul(np.swapaxes(g, 1, 2), g)
    return m, n


def fit_quadrics(q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched Taubin quadric fit.

    Parameters
    ----------
    q : (S, k, 3) float
        Neighbour coordinates, centred at each sample and scaled to about unit size.
    w : (S, k) float
        1 for a real neighbour, 0 for padding.

    Returns
    -------
    coeffs : (S, 10) float
        Quadric coefficients in the order of ``phi`` (unit norm of the first nine).
    ok : (S,) bool
        The fit is finite and well posed.
    """
    m, n = _design(q, w)
    cnt = m[:, 9, 9]
    safe = np.where(cnt > 0, cnt, 1.0)
    mp = m[:, :9, :9] - m[:, :9, 9, None] * m[:, None, 9, :9] / safe[:, None, None]
    # a tiny ridge on the quadratic terms picks the plane itself among the quadrics that vanish
    # on planar data (z, z^2, xz, yz all fit z = 0 exactly)
    mp[:, _QUAD, _QUAD] += _RIDGE * cnt[:, None]
    np_ = n[:, :9, :9]
    tr = np.trace(np_, axis1=1, axis2=2)
    np_ = np_ + (1e-9 * np.maximum(tr, 1e-12))[:, None, None] * np.eye(9)
    ok = cnt > 0
    try:
        chol = np.linalg.cholesky(np_)
    except np.linalg.LinAlgError:  # some singular N: regularise those rows harder
        np_ = np_ + (1e-6 * np.maximum(tr, 1e-12))[:, None, None] * np.eye(9)
        chol = np.linalg.cholesky(np_)
    linv = np.linalg.inv(chol)
    a = linv @ mp @ np.swapaxes(linv, 1, 2)
    a = 0.5 * (a + np.swapaxes(a, 1, 2))
    _, vec = np.linalg.eigh(a)
    c9 = np.einsum("sba,sb->sa", linv, vec[:, :, 0])  # L^-T v
    c9 /= np.linalg.norm(c9, axis=1, keepdims=True)
    c0 = -np.einsum("sa,sa->s", m[:, 9, :9], c9) / safe
    coeffs = np.concatenate([c9, c0[:, None]], axis=1)
    ok &= np.isfinite(coeffs).all(1)
    return coeffs, ok


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t1 = orthonormal_axis(n)
    return t1, np.cross(n, t1)


def taubin_frames(
    points: PointsLike,
    samples: np.ndarray,
    params: FrameParams | None = None,
    *,
    tree: cKDTree | None = None,
    viewpoint: np.ndarray | None = None,
    reference_normals: np.ndarray | None = None,
) -> LocalFrames:
    """Normal, curvature axis and binormal at each sample by a Taubin quadric fit.

    Parameters
    ----------
    points : Cloud or (N, 3) float
        The cloud (m).
    samples : (S, 3) float
        Sample positions (m), usually points of the cloud.
    params : FrameParams, optional
        Fit radius and neighbour counts.
    tree : cKDTree, optional
        A KD-tree of ``points`` to reuse.
    viewpoint : (3,) float, optional
        Normals are flipped to face this point (the sensor).
    reference_normals : (S, 3) float, optional
        Instead, normals are flipped to agree with these (e.g. oriented PCA normals).

    Returns
    -------
    LocalFrames
        One frame per sample; ``valid`` is False where the neighbourhood is too small.

    References
    ----------
    Thesis section 3.1.2, Fig. 3.5b; agile_grasp's local frames (Taubin quadric per sample).
    """
    p = params or FrameParams()
    pts = as_points(points, name="points")
    smp = np.asarray(samples, dtype=np.float64).reshape(-1, 3)
    if tree is None:
        tree = cKDTree(pts)
    s = len(smp)
    k = min(p.max_neighbours, len(pts))
    dist, idx = tree.query(smp, k=k, distance_upper_bound=p.radius)
    dist = dist.reshape(s, k)
    idx = idx.reshape(s, k)
    valid_nb = np.isfinite(dist)
    count = valid_nb.sum(1)
    q = (pts[np.where(valid_nb, idx, 0)] - smp[:, None, :]) / p.radius
    w = valid_nb.astype(np.float64)
    q *= w[..., None]
    coeffs, ok = fit_quadrics(q, w)
    grad = coeffs[:, 6:9]
    gnorm = np.linalg.norm(grad, axis=1)
    ok &= (count >= p.min_neighbours) & (gnorm > 1e-9)
    normals = _unit(grad)
    c = coeffs
    hess = np.stack([
        np.stack([2 * c[:, 0], c[:, 3], c[:, 4]], -1),
        np.stack([c[:, 3], 2 * c[:, 1], c[:, 5]], -1),
        np.stack([c[:, 4], c[:, 5], 2 * c[:, 2]], -1),
    ], axis=1) / np.where(gnorm > 0, gnorm, 1.0)[:, None, None] / p.radius  # 1/m
    t1, t2 = _tangent_basis(normals)
    a = np.einsum("si,sij,sj->s", t1, hess, t1)
    b = np.einsum("si,sij,sj->s", t1, hess, t2)
    d = np.einsum("si,sij,sj->s", t2, hess, t2)
    theta = 0.5 * np.arctan2(2 * b, a - d)
    root = np.sqrt(((a - d) / 2) ** 2 + b ** 2)
    lam1, lam2 = (a + d) / 2 + root, (a + d) / 2 - root
    e1 = np.cos(theta)[:, None] * t1 + np.sin(theta)[:, None] * t2  # eigenvector of lam1
    e2 = -np.sin(theta)[:, None] * t1 + np.cos(theta)[:, None] * t2
    first_is_min = np.abs(lam1) <= np.abs(lam2)
    axes = np.where(first_is_min[:, None], e1, e2)
    curv = np.stack([np.where(first_is_min, lam1, lam2), np.where(first_is_min, lam2, lam1)], axis=1)
    if reference_normals is not None:
        ref = np.asarray(reference_normals, dtype=np.float64).reshape(s, 3)
        flip = np.einsum("ij,ij->i", normals, np.nan_to_num(ref)) < 0
    elif viewpoint is not None:
        vp = np.asarray(viewpoint, dtype=np.float64).reshape(3)
        if not np.isfinite(vp).all():
            raise InvalidParameterError(f"viewpoint must be 3 finite numbers, got {viewpoint!r}")
        flip = np.einsum("ij,ij->i", normals, vp - smp) < 0
    else:
        flip = np.zeros(s, dtype=bool)
    normals = np.where(flip[:, None], -normals, normals)
    curv = np.where(flip[:, None], -curv, curv)
    binormals = np.cross(normals, axes)
    ok &= np.isfinite(normals).all(1) & np.isfinite(axes).all(1)
    return LocalFrames(smp, normals, axes, binormals, curv, ok)
