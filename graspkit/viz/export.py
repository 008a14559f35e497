"""Scene export: the cloud, the tote and the top-k grasps as gripper meshes, to ``.glb`` or ``.ply``.

A ``.glb`` (binary glTF) holds one node per part: ``cloud`` (a point primitive), ``tote`` (if
given) and ``grasp_000``, ``grasp_001``... (one mesh per grasp, best first).  It opens in any glTF
viewer (Blender, three.js, Windows 3D Viewer, https://gltf-viewer.donmccurdy.com/).  A ``.ply`` is
one vertex-coloured mesh: the cloud's points are its unreferenced vertices, the grippers and the
tote its faces (MeshLab, CloudCompare).

Gripper meshes are built from :class:`graspkit.grippers.GripperSpec`, in the tool frame (z the
approach, x the closing direction, the origin at the contact): a suction cup is a cylinder of
``cup_outer_diameter`` behind the contact with a thin shaft; a parallel gripper is two finger
boxes (``finger_thickness x finger_depth x finger_length``) set ``width`` apart and a palm box.
Colours run from dark purple (lowest shown score) to yellow (highest).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..cloud.types import PointsLike, as_cloud
from ..errors import InvalidParameterError
from ..grasp import Grasps
from ..grippers import GripperSpec, get_gripper

__all__ = ["gripper_mesh", "grasp_meshes", "score_colors", "cloud_colors", "export_scene", "EXPORT_SUFFIXES"]

EXPORT_SUFFIXES = (".glb", ".ply")

#: Longest finger or shaft drawn (m): the Pincher's 35 cm fingers would hide the object.
MAX_DRAWN_LENGTH_M = 0.05

# Anchors of the viridis colour map (matplotlib's default), for a dependency-free colour scale.
_VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], float)


def score_colors(values: Any, lo: float | None = None, hi: float | None = None) -> np.ndarray:
    """``(k, 3)`` uint8 viridis colours of ``values`` scaled to ``[lo, hi]`` (default: their range)."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size == 0:
        return np.zeros((0, 3), np.uint8)
    fin = np.isfinite(v)
    lo = float(np.min(v[fin])) if lo is None and fin.any() else (0.0 if lo is None else lo)
    hi = float(np.max(v[fin])) if hi is None and fin.any() else (1.0 if hi is None else hi)
    t = np.clip((np.where(fin, v, lo) - lo) / (hi - lo), 0, 1) if hi > lo else np.ones_like(v)
    x = t * (len(_VIRIDIS) - 1)
    i = np.minimum(x.astype(int), len(_VIRIDIS) - 2)
    f = (x - i)[:, None]
    return np.round(_VIRIDIS[i] * (1 - f) + _VIRIDIS[i + 1] * f).astype(np.uint8)


def cloud_colors(cloud: Any) -> np.ndarray:
    """``(N, 3)`` uint8 point colours: the cloud's ``rgb`` field, else a grey-blue ramp over height z."""
    rgb = cloud.fields.get("rgb")
    if rgb is not None and np.asarray(rgb).shape == (len(cloud), 3) and np.asarray(rgb).any():  # all-0 = no colour
        return np.asarray(rgb, dtype=np.uint8)
    z = cloud.points[:, 2]
    fin = np.isfinite(z)
    if not fin.any():
        return np.full((len(cloud), 3), 160, np.uint8)
    lo, hi = np.min(z[fin]), np.max(z[fin])
    t = np.clip((np.nan_to_num(z, nan=lo) - lo) / (hi - lo), 0, 1) if hi > lo else np.full(len(z), 0.5)
    g = (90 + 140 * t).astype(np.uint8)
    return np.stack([g, g, np.minimum(g.astype(int) + 25, 255).astype(np.uint8)], axis=1)


def _box(center: np.ndarray, size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.creation.box(extents=size)
    return np.asarray(m.vertices) + center, np.asarray(m.faces)


def _cylinder(radius: float, z0: float, z1: float, sections: int = 24) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.creation.cylinder(radius=radius, segment=[[0, 0, z0], [0, 0, z1]], sections=sections)
    return np.asarray(m.vertices), np.asarray(m.faces)


def _join(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    verts, faces, off = [], [], 0
    for v, f in parts:
        verts.append(v)
        faces.append(f + off)
        off += len(v)
    return np.concatenate(verts), np.concatenate(faces)


def gripper_mesh(gripper: str | GripperSpec, width: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The gripper in its tool frame: ``(V, 3)`` vertices (m) and ``(F, 3)`` triangle indices.

    Parameters
    ----------
    gripper : str or GripperSpec
        A registered name or a spec.
    width : float, optional
        Opening between the fingers (m), parallel grippers only; default ``max_opening``.
    """
    spec = get_gripper(gripper)
    if spec.is_suction:
        r = max(spec.cup_radius, 1e-3)
        lip = max(spec.cup_outer_diameter / 2, 0.005)
        shaft = min(max(spec.tool_length, lip), MAX_DRAWN_LENGTH_M)
        return _join([_cylinder(r, -lip, 0.0), _cylinder(r * 0.3, -shaft - lip, -lip)])
    w = spec.max_opening if width is None or not np.isfinite(width) else float(np.clip(width, 0, spec.max_opening))
    t = max(spec.finger_thickness, 1e-3)
    d = max(spec.finger_depth, 1e-3)
    L = min(max(spec.finger_length, 0.01), MAX_DRAWN_LENGTH_M)
    parts = [_box(np.array([s * (w / 2 + t / 2), 0.0, -L / 2]), np.array([t, d, L])) for s in (-1.0, 1.0)]
    parts.append(_box(np.array([0.0, 0.0, -L - t / 2]), np.array([w + 2 * t, d, t])))
    return _join(parts)


def grasp_meshes(grasps: Grasps, gripper: str | GripperSpec | None = None, *, top: int | None = 20) -> list[tuple[np.ndarray, np.ndarray]]:
    """The top grasps as meshes in the cloud frame: one ``(vertices, faces)`` per grasp, best first."""
    if top is not None and (isinstance(top, bool) or int(top) < 0):
        raise InvalidParameterError(f"top must be >= 0 grasps or None, got {top!r}")
    g = grasps.sorted().top(int(top)) if top is not None else grasps.sorted()
    name = gripper if gripper is not None else (g.gripper or "pincher")
    spec = get_gripper(name)
    out = []
    for pose, width in zip(g.poses, g.widths):
        v, f = gripper_mesh(spec, None if spec.is_suction else width)
        out.append((v @ pose[:3, :3].T + pose[:3, 3], f))
    return out


def export_scene(
    path: str | os.PathLike,
    cloud: PointsLike,
    grasps: Grasps | None = None,
    *,
    gripper: str | GripperSpec | None = None,
    top: int | None = 20,
    tote: Any = None,
    tote2cloud: Any = None,
    max_points: int = 500_000,
) -> Path:
    """Write the cloud, the tote and the top grasps to a ``.glb`` or ``.ply`` file.

    Parameters
    ----------
    path : str or path-like
        ``.glb`` (one node per part) or ``.ply`` (one coloured mesh).
    cloud : Cloud or (N, 3) array-like
        Points in metres; coloured by their ``rgb`` field, else by height.
    grasps : Grasps, optional
        Drawn best first, coloured by score (viridis).
    gripper : str or GripperSpec, optional
        The gripper to draw; default ``grasps.gripper``.
    top : int or None
        How many grasps to draw (None: all).
    tote : object with ``meshes() -> trimesh.Trimesh``, optional
        E.g. :data:`graspkit.scene.tote.ARC_TOTE`; drawn translucent grey.
    tote2cloud : (4, 4) float, optional
        Pose of the tote in the cloud frame (default identity).
    max_points : int
        Clouds with more finite points are subsampled evenly to this many.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InvalidParameterError
        An unknown suffix or a bad ``top`` / ``max_points``.
    """
    import trimesh

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in EXPORT_SUFFIXES:
        raise InvalidParameterError(f"export format {suffix or '(no suffix)'!r} is not supported (valid: {', '.join(EXPORT_SUFFIXES)})")
    if isinstance(max_points, bool) or int(max_points) < 1:
        raise InvalidParameterError(f"max_points must be >= 1, got {max_points!r}")
    c = as_cloud(cloud, name="cloud").finite()
    keep = np.linspace(0, len(c) - 1, int(max_points)).astype(int) if len(c) > max_points else slice(None)
    pts, cols = c.points[keep], cloud_colors(c)[keep]
    meshes = grasp_meshes(grasps, gripper, top=top) if grasps is not None and len(grasps) else []
    scores = grasps.sorted().scores[: len(meshes)] if meshes else np.zeros(0)
    colours = score_colors(scores)
    tote_mesh = None
    if tote is not None:
        tote_mesh = tote.meshes().copy()
        if tote2cloud is not None:
            tote_mesh.apply_transform(np.asarray(tote2cloud, dtype=np.float64))
    if suffix == ".glb":
        scene = trimesh.Scene()
        alpha = np.full((len(pts), 1), 255, np.uint8)
        scene.add_geometry(trimesh.PointCloud(pts, colors=np.hstack([cols, alpha])), node_name="cloud", geom_name="cloud")
        if tote_mesh is not None:
            tote_mesh.visual.face_colors = [150, 150, 150, 90]
            scene.add_geometry(tote_mesh, node_name="tote", geom_name="tote")
        for i, ((v, f), col) in enumerate(zip(meshes, colours)):
            m = trimesh.Trimesh(v, f, process=False)
            m.visual.face_colors = np.append(col, 255)
            scene.add_geometry(m, node_name=f"grasp_{i:03d}", geom_name=f"grasp_{i:03d}")
        data = scene.export(file_type="glb")
    else:
        parts = [(pts, np.zeros((0, 3), int), cols)]
        if tote_mesh is not None:
            parts.append((np.asarray(tote_mesh.vertices), np.asarray(tote_mesh.faces), np.full((len(tote_mesh.vertices), 3), 150, np.uint8)))
        parts += [(v, f, np.tile(col, (len(v), 1))) for (v, f), col in zip(meshes, colours)]
        verts, faces = _join([(v, f) for v, f, _ in parts])
        vcol = np.concatenate([c3 for _, _, c3 in parts])
        m = trimesh.Trimesh(verts, faces, vertex_colors=np.hstack([vcol, np.full((len(vcol), 1), 255, np.uint8)]), process=False)
        data = m.export(file_type="ply")
    from ..cloud.io import atomic_write_bytes

    atomic_write_bytes(p, data)
    return p
