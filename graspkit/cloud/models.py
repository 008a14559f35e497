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

from typing import Any

import numpy as np

from ..errors import InvalidParameterError, UnknownMethodError
from ..transforms import orthonormal_axis
from ._model_base import (
    DEFAULT_EPS_ANGLE,
    REFIT_MAX_POINTS,
    CylinderParams,
    LineParams,
    PlaneParams,
    PreparedPoints,
    SACModel,
    SphereParams,
    even_subset,
)
from ._model_kinds import CylinderModel, LineModel, PlaneModel, SphereModel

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
    "REFIT_MAX_POINTS",
    "even_subset",
    "plane_residuals",
    "cylinder_residuals",
    "refit_cylinder_linear",
]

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


# ----------------------------------------------------------------------------------------------
# single-model helpers (one model, all points): residuals and a linear cylinder refit
# ----------------------------------------------------------------------------------------------
def plane_residuals(normal: np.ndarray, d: float, points: np.ndarray) -> np.ndarray:
    """Unsigned distances ``|n . p + d|`` (m) of ``(N, 3)`` points to the plane ``(normal, d)``."""
    return np.abs(points @ normal + d)


def cylinder_residuals(model: CylinderParams, points: np.ndarray, normals: np.ndarray | None = None,
                       normal_weight: float = 0.0) -> np.ndarray:
    """PCL's cylinder residual ``w * angle(normal, radial) + (1 - w) * |radial distance - r|``.

    Parameters
    ----------
    model : CylinderParams
        ``point_on_axis``, unit ``axis`` and ``radius`` (m).
    points : (N, 3) float
    normals : (N, 3) float, optional
        Unit normals; without them (or with ``normal_weight == 0``) the residual is the distance.
    normal_weight : float
        ``w`` in [0, 1]; the angle is in radians.

    Returns
    -------
    (N,) float
    """
    rel = points - model.point_on_axis
    radial = rel - np.outer(rel @ model.axis, model.axis)
    rn = np.linalg.norm(radial, axis=1)
    dist = np.abs(rn - model.radius)
    if normals is None or normal_weight == 0:
        return dist
    cos = np.abs(np.einsum("ij,ij->i", normals, radial)) / np.maximum(rn, 1e-12)
    return normal_weight * np.arccos(np.clip(cos, 0.0, 1.0)) + (1 - normal_weight) * dist


def refit_cylinder_linear(points: np.ndarray, normals: np.ndarray) -> CylinderParams | None:
    """Linear least-squares cylinder through inliers with normals.

    The axis is the direction most perpendicular to the normals (the smallest eigenvector of
    ``sum n n^T``); the points projected on the plane perpendicular to it are fitted with a circle
    by the algebraic (Kasa) least squares.  Two small linear solves, instead of the nonlinear
    :meth:`CylinderModel.refit`.

    Parameters
    ----------
    points : (K, 3) float
    normals : (K, 3) float
        Unit normals (any sign).

    Returns
    -------
    CylinderParams or None
        None when the points are degenerate (fewer than 5, all on a line, or no circle).
    """
    if len(points) < 5:
        return None
    _, vecs = np.linalg.eigh(normals.T @ normals)
    a = vecs[:, 0]
    e1 = orthonormal_axis(a)
    e2 = np.cross(a, e1)
    u, w = points @ e1, points @ e2
    A = np.column_stack([u, w, np.ones_like(u)])
    sol, _, rank, _ = np.linalg.lstsq(A, u * u + w * w, rcond=None)
    if rank < 3:
        return None
    cu, cw = sol[0] / 2, sol[1] / 2
    r2 = sol[2] + cu * cu + cw * cw
    if not np.isfinite(r2) or r2 <= 0:
        return None
    return CylinderParams(cu * e1 + cw * e2 + float((points @ a).mean()) * a, a, float(np.sqrt(r2)))
