"""Clutter mode's segmentation: the tote background removed, then the surfaces of the foreground.

:func:`remove_background` drops the tote's floor and walls (from the known :class:`graspkit.workspace.Tote`
or as dominant planes); :func:`extract_surfaces` splits the foreground into Euclidean clusters
(:func:`graspkit.cloud.segment.euclidean_clusters`) and each cluster into planes, a cylinder and the rest.

References
----------
Thesis section 6.2 (future work: clutter), section 3.1.3 (PROSAC planes and cylinders).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..cloud.segment import euclidean_clusters
from ..cloud.types import PointsLike, as_cloud
from ..errors import GraspkitError
from .._validate import as_rng, check_up
from .clutter_params import ClutterParams

__all__ = ["Surface", "heights", "remove_background", "extract_surfaces", "euclidean_clusters"]

log = logging.getLogger(__name__)

_KINDS = ("plane", "cylinder", "rest")


@dataclass(frozen=True)
class Surface:
    """One extracted surface of the tote cloud.

    Attributes
    ----------
    indices : (K,) int
        Rows of the *input* cloud on the surface.
    kind : str
        ``"plane"``, ``"cylinder"`` or ``"rest"`` (what the shape extraction left).
    cluster : int
        Euclidean cluster the surface came from.
    top : float
        Highest point of the surface above the floor (m), the 95th percentile.
    n_voxels : int
        Surface size in voxels.
    group : int
        Shape the surface is a connected piece of: the pieces of one plane or cylinder of a cluster
        share it (an item's face cut into pieces by what lies on it is one group); -1 when unknown.
    """

    indices: np.ndarray
    kind: str
    cluster: int
    top: float
    n_voxels: int
    group: int = -1


def heights(points: np.ndarray, up: np.ndarray, params: ClutterParams) -> np.ndarray:
    """Height of ``points`` (N, 3) above the tote floor along ``up`` (m)."""
    return params.tote.heights(points, up)


def remove_background(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), params: ClutterParams | None = None,
                      rng: None | int | np.random.Generator = None, workspace: Any = None) -> np.ndarray:
    """Mask of the points that are not tote floor, tote walls or outside the tote.

    Parameters
    ----------
    points : Cloud or (N, 3) float
        The whole tote cloud (m), NaN rows allowed (never kept).
    up : (3,) float
        Direction against gravity.
    params : ClutterParams, optional
        ``background`` selects the method: the workspace or found planes (``"auto"``), the known
        tote box, the found planes, or none.
    rng : None, int or Generator
        Seeds the plane extraction.
    workspace : graspkit.workspace.Tote, optional
        The known container.

    Returns
    -------
    (N,) bool

    References
    ----------
    Thesis section 6.2; section 3.1.3 (PROSAC planes).
    """
    from .clutter_tote import find_support

    return find_support(points, up=up, params=params, workspace=workspace, rng=rng).foreground


def extract_surfaces(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), params: ClutterParams | None = None,
                     rng: None | int | np.random.Generator = None,
                     foreground: np.ndarray | None = None,
                     support_heights: Callable[[np.ndarray], np.ndarray] | None = None) -> list[Surface]:
    """Split a tote cloud into item surfaces: background removal, clusters, planes, cylinders.

    Parameters
    ----------
    points : Cloud or (N, 3) float
        The whole tote cloud (m).
    up : (3,) float
        Direction against gravity.
    params : ClutterParams, optional
    rng : None, int or Generator
        Seeds PROSAC.
    foreground : (N,) bool, optional
        A precomputed :func:`remove_background` mask.
    support_heights : callable, optional
        Heights above the floor of (K, 3) points (m); default the default tote's floor.

    Returns
    -------
    list of Surface
        Highest first, at most ``params.max_surfaces``; indices refer to the input rows.

    References
    ----------
    Thesis section 3.1.3 (PROSAC plane / cylinder), section 6.2.
    """
    from ..cloud.filters import voxel_grid
    from ..cloud.normals import estimate_normals
    from ..cloud.sac import extract_models

    params = params or ClutterParams()
    upv = check_up(up)
    gen = as_rng(rng)
    cloud = as_cloud(points)
    if foreground is None:
        foreground = remove_background(cloud, up=upv, params=params, rng=gen)
    idx = np.flatnonzero(foreground)
    if len(idx) < params.min_surface_points:
        return []
    vox = voxel_grid(cloud.points[idx], params.voxel_size, return_inverse=True)
    vp = vox.points
    inv = vox.inverse
    clusters = euclidean_clusters(vp, params.cluster_tolerance, params.min_surface_points)
    normals = None
    if params.cylinders:
        normals, _ = estimate_normals(vp, k=12, viewpoint=None, orient_to=tuple(upv))
    pieces: list[tuple[np.ndarray, str, int, int]] = []  # (voxel indices, kind, cluster, shape group)
    group = -1
    for c in range(int(clusters.max()) + 1 if len(clusters) else 0):  # one loop per cluster
        cv = np.flatnonzero(clusters == c)
        left = np.ones(len(cv), dtype=bool)
        shapes: list[tuple[np.ndarray, str]] = []
        if params.max_planes > 0 and len(cv) >= 2 * params.min_surface_points:
            for _, mask in extract_models(vp[cv], "plane", n_models=params.max_planes,
                                          min_inliers=params.min_surface_points,
                                          threshold=params.plane_threshold, rng=gen):
                shapes.append((mask, "plane"))
                left &= ~mask
        else:
            shapes.append((left.copy(), "rest"))
            left[:] = False
        if params.cylinders and np.count_nonzero(left) >= 2 * params.min_surface_points:
            sub = np.flatnonzero(left)
            try:
                cyl = extract_models(vp[cv[sub]], "cylinder", n_models=2, min_inliers=params.min_surface_points,
                                     normals=normals[cv[sub]], threshold=params.cylinder_threshold, rng=gen)
            except GraspkitError as exc:  # degenerate remainder
                log.debug("cylinder extraction skipped: %s", exc)
                cyl = []
            for _, mask in cyl:
                full = np.zeros(len(cv), dtype=bool)
                full[sub[mask]] = True
                shapes.append((full, "cylinder"))
                left &= ~full
        if np.count_nonzero(left) >= params.min_surface_points:
            shapes.append((left, "rest"))
        for mask, kind in shapes:
            members = cv[mask]
            sub_lab = euclidean_clusters(vp[members], params.cluster_tolerance, params.min_surface_points)
            group += 1
            for s in range(int(sub_lab.max()) + 1 if len(sub_lab) else 0):
                pieces.append((members[sub_lab == s], kind, c, group))
    surfaces = []
    h_vox = support_heights(vp) if support_heights is not None else heights(vp, upv, params)
    for members, kind, c, group in pieces:
        sel = np.zeros(len(vp), dtype=bool)
        sel[members] = True
        rows = np.flatnonzero(sel[inv])
        surfaces.append(Surface(indices=idx[rows], kind=kind, cluster=int(c),
                                top=float(np.percentile(h_vox[members], 95)), n_voxels=len(members),
                                group=group))
    surfaces.sort(key=lambda s: -s.top)
    return surfaces[: params.max_surfaces]
