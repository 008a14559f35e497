"""CNA stages 3-6: the shape's centroid, the candidate contacts and their normals, the comfortable
roll and the score (thesis Figure 3.7, Eqs. 3.8-3.14); the stow-mode approaches.

References
----------
Thesis section 3.1.3 (Figures 3.7-3.9, Eqs. 3.8-3.14), sections 5.2-5.3.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InvalidParameterError
from ..transforms import orthonormal_axis
from . import quality, stow
from .params import CNAParams, RollParams
from .shape import ShapeFit

__all__ = ["shape_centroid", "near_centroid", "thin_candidates", "patch_normals", "default_roll_reference",
           "comfortable_frames", "score_grasps", "stow_approaches"]


# ----------------------------------------------------------------------------------------------
# stages 3-4: centroid, Eq. 3.8, normals
# ----------------------------------------------------------------------------------------------
def shape_centroid(points: np.ndarray, fit: ShapeFit, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """Centroid of the extracted shape, placed on its surface (CNA step 3).

    For a plane it is the mean of the inliers (which lies on the plane).  For a cylinder the
    mean of the inliers lies inside the cylinder; it is pushed out radially onto the surface, to
    the middle of the visible side (for a can lying down seen from above: its crest).

    Parameters
    ----------
    points : (N, 3) float
        The downsampled cloud.
    fit : ShapeFit
    up : (3,) float
        Used when the inliers' mean is on the axis (the visible side is then unknown).

    Returns
    -------
    (3,) float
    """
    c = points[fit.inliers].mean(axis=0)
    if fit.kind == "plane":
        n = fit.model.normal
        return c - (c @ n + fit.model.d) * n
    a, p0, r = fit.model.axis, fit.model.point_on_axis, fit.model.radius
    foot = p0 + ((c - p0) @ a) * a
    radial = c - foot
    if np.linalg.norm(radial) < 1e-6:
        radial = up - (up @ a) * a
        if np.linalg.norm(radial) < 1e-6:
            radial = orthonormal_axis(a)
    return foot + r * radial / np.linalg.norm(radial)


def near_centroid(points: np.ndarray, centroid: np.ndarray, max_distance: float) -> np.ndarray:
    """Boolean mask of the points within ``max_distance`` of ``centroid`` (Eq. 3.8).

    Parameters
    ----------
    points : (M, 3) float
    centroid : (3,) float
    max_distance : float
        Metres.

    Returns
    -------
    (M,) bool

    References
    ----------
    Thesis section 3.1.3, Eqs. 3.7-3.8 (L2 distance to the centroid, thresholded).
    """
    d = np.linalg.norm(np.asarray(points, dtype=np.float64) - centroid, axis=1)
    return d <= max_distance


def thin_candidates(points: np.ndarray, idx: np.ndarray, spacing: float) -> np.ndarray:
    """One point of ``points[idx]`` per cell of a ``spacing`` grid (the one nearest the cell's centre).

    Candidates closer than the robot's precision (about 1 cm) are redundant; thinning them bounds
    the patch fits.  ``spacing = 0`` keeps all.
    """
    if spacing <= 0 or len(idx) < 2:
        return idx
    sub = points[idx]
    rel = (sub - sub.min(axis=0)) / spacing
    ijk = np.floor(rel).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    d = np.einsum("ij,ij->i", rel - ijk - 0.5, rel - ijk - 0.5)
    order = np.lexsort((d, key))  # by cell, nearest the centre first
    ks = key[order]
    first = order[np.r_[True, ks[1:] != ks[:-1]]]
    return idx[np.sort(first)]


def patch_normals(tree: cKDTree, points: np.ndarray, centers: np.ndarray, radius: float, *, spacing: float,
                  reference_normals: np.ndarray, tangent_x: np.ndarray, margin: float = 0.0,
                  weights: np.ndarray | None = None, height: float | None = None,
                  centroid_only: bool = False) -> Any:
    """Surface normals at ``centers`` from the plane fit of their tool-sized patches (CNA step 4).

    A thin wrapper of :func:`graspkit.cna.quality.patch_statistics` choosing the neighbour
    capacity from the point ``spacing``; the same fit gives the gripper tests their planarity and
    coverage.
    """
    h = radius if height is None else height
    k = quality.neighbour_capacity(float(np.hypot(radius + margin, h)), spacing, len(points))
    return quality.patch_statistics(tree, points, centers, radius, k=k, reference_normals=reference_normals,
                                    tangent_x=np.broadcast_to(tangent_x, np.shape(centers)), margin=margin,
                                    weights=weights, height=h, centroid_only=centroid_only)


# ----------------------------------------------------------------------------------------------
# stage 5: poses with the comfortable roll
# ----------------------------------------------------------------------------------------------
def default_roll_reference(up: np.ndarray, roll: RollParams = RollParams()) -> np.ndarray:
    """Unit horizontal reference for tool x and for the Eq. 3.14 axes (3,).

    ``roll.roll_reference`` (or the cloud's x axis, or its y axis when x is parallel to ``up``)
    with its component along ``up`` removed.
    """
    up = np.asarray(up, dtype=np.float64)
    candidates = [np.asarray(roll.roll_reference)] if roll.roll_reference is not None else []
    candidates += [np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
    for r in candidates:
        h = r - (r @ up) * up
        if np.linalg.norm(h) > 0.2:
            return h / np.linalg.norm(h)
    raise InvalidParameterError(f"roll_reference {roll.roll_reference} is parallel to up {tuple(up)}")


def comfortable_frames(approaches: np.ndarray, up: np.ndarray, reference: np.ndarray,
                       roll_offset_deg: float = 0.0) -> np.ndarray:
    """Tool rotations with z = approach and the preassigned "comfortable" roll (CNA step 5).

    Tool x is ``reference`` projected onto the plane perpendicular to the approach.  Where the
    approach is within ~12 degrees of ``reference``, the reference turned 90 degrees about ``up``
    is used.  Then the frame is turned by ``roll_offset_deg`` about z (thesis Eqs. 3.11-3.13: a
    rotation about z composed with the normal's orientation).

    Parameters
    ----------
    approaches : (M, 3) float
        Tool z axes (into the surface).
    up : (3,) float
        Unit vector against gravity.
    reference : (3,) float
        Unit horizontal reference (see :func:`default_roll_reference`).
    roll_offset_deg : float
        Extra roll, degrees.

    Returns
    -------
    (M, 3, 3) float
        Columns: tool x, y, z in the cloud frame.

    References
    ----------
    Thesis section 3.1.3 (Eqs. 3.9-3.13) and 5.3 ("preassigned angular rolls around the z-axis").
    """
    z = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    alt = np.cross(up, reference)
    x = reference - (z @ reference)[:, None] * z
    x_alt = alt - (z @ alt)[:, None] * z
    nx = np.linalg.norm(x, axis=1, keepdims=True)
    na = np.linalg.norm(x_alt, axis=1, keepdims=True)
    x = np.where(nx > 0.2, x / np.maximum(nx, 1e-300), x_alt / np.maximum(na, 1e-300))
    y = np.cross(z, x)
    if roll_offset_deg:
        c, s = np.cos(np.deg2rad(roll_offset_deg)), np.sin(np.deg2rad(roll_offset_deg))
        x, y = c * x + s * y, -s * x + c * y
    return np.stack([x, y, z], axis=-1)


# ----------------------------------------------------------------------------------------------
# stage 6: scoring
# ----------------------------------------------------------------------------------------------
def score_grasps(positions: np.ndarray, approaches: np.ndarray, *, up: np.ndarray, x_axis: np.ndarray,
                 params: CNAParams, seal: np.ndarray, center_of_mass: np.ndarray,
                 patch_radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scores (higher is better) of the grasps, with the terms they are built from.

    ``thesis``: ``score = -S_i`` (Eq. 3.14, see :func:`graspkit.cna.quality.thesis_penalty`).
    ``quality``: ``score = -(S_i + w_com d_com + w_seal r (1 - q_seal))`` with ``d_com`` the
    centre-of-mass offset from the tool axis, ``q_seal`` the seal quality and ``r`` the patch
    radius (so a seal deficit is weighed in metres, like the position terms).

    Returns
    -------
    score, thesis_score, com : (M,) float each
        The score used, ``-S_i``, and ``d_com`` (m).

    References
    ----------
    Thesis section 3.1.3, Eq. 3.14.
    """
    s = params.ranking
    penalty = quality.thesis_penalty(positions, up, x_axis, w_x=s.w_x, w_y=s.w_y, w_z=s.w_z)
    com = quality.com_offset(positions, approaches, center_of_mass)
    if s.scoring == "thesis":
        return -penalty, -penalty, com
    total = penalty + s.w_com * com + s.w_seal * patch_radius * (1.0 - seal)
    return -total, -penalty, com


def stow_approaches(normals: np.ndarray, up: np.ndarray, reference: np.ndarray,
                     p: CNAParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Stow mode: classify and build the basis-frame approaches (see :mod:`graspkit.cna.stow`)."""
    if p.stow.tote is not None:
        east, north = p.stow.tote.axes(up)
    else:
        east, north = reference, np.cross(up, reference)
    codes = stow.classify_walls(normals, up, east, north, p.stow.tilt_threshold_c)
    if p.stow.snap_to_basis:
        rows, approach, dev = stow.basis_options(codes, normals, up, east, north, p.stow)
    else:
        rows = np.arange(len(normals))
        approach, dev = -normals, np.zeros(len(normals))
    return rows, approach, dev, codes[rows]
