"""Item models: repair of the scanned ARC'17 meshes, primitives, stable resting poses.

The 16 jsk_apc scans are noisy, fragmented triangle soups (``vn -nan`` lines, thousands of
disconnected pieces, non-manifold edges, long "spike" triangles and a support-plane slab).  They are
made usable by :func:`repair_scan`:

1. clean: drop non-finite vertices, merge vertices, drop duplicate, degenerate and spike faces;
2. solidify: voxelise the surface (``pitch_m``), close gaps with a morphological closing, fill the
   interior (hole filling plus carving along the three axes), keep the largest connected part;
3. mesh the solid with marching cubes and Taubin smoothing: a watertight mesh with a volume;
4. ``model="hull"`` replaces a convex-like item by the convex hull of that solid;
5. scale along the oriented bounding box to the official dimensions (the true sizes: the scans
   are 1-3 cm too large), express it in its box frame and centre it at the centre of mass.

The processed meshes and the stable poses of all 40 items are shipped in
``graspkit/data/arc2017_models.npz`` (installed users have no ``../shared/data``);
``python -m graspkit.scene.archive SHARED_DATA_DIR [OUT.npz]`` rebuilds it (deterministic).

References
----------
Thesis section 4.1 (the ARC'17 items); docs/scenes.md (item models).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import trimesh
from scipy import ndimage

from ..errors import InvalidParameterError, ModelFileError

__all__ = [
    "clean_scan",
    "surface_lattice",
    "solidify",
    "repair_scan",
    "box_mesh",
    "cylinder_mesh",
    "stable_poses",
    "load_model_archive",
    "load_mesh",
    "MODEL_ARCHIVE",
]

#: Package file with the repaired scans (``<item>/vertices`` float32, ``<item>/faces`` int32) and the
#: stable poses of every catalog item (``<item>/poses`` (P, 4, 4), ``<item>/pose_probs`` (P,)).
MODEL_ARCHIVE = Path(__file__).resolve().parents[1] / "data" / "arc2017_models.npz"

#: A face whose longest edge exceeds this many times the median edge is a scanner spike.
SPIKE_EDGE_FACTOR = 6.0
#: Marching-cubes level of the blurred (sigma = 0.7 voxel) occupancy: the boundary voxels' centres.
ISO_LEVEL = 0.76
#: Sides of the cylinder primitives.
CYLINDER_SECTIONS = 32


def load_mesh(mesh_or_path: Any) -> trimesh.Trimesh:
    """A Trimesh from a path or a trimesh object, vertices and faces only (colours, NaN normals dropped)."""
    if isinstance(mesh_or_path, trimesh.Trimesh):
        src = mesh_or_path
    else:
        path = Path(mesh_or_path)
        if not path.is_file():
            raise ModelFileError(f"mesh file not found: {path}")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                src = trimesh.load(str(path), process=False, force="mesh")
        except Exception as exc:  # trimesh raises many kinds on bad files
            raise ModelFileError(f"could not read mesh {path}: {exc}") from None
        if not isinstance(src, trimesh.Trimesh) or len(src.faces) == 0:
            raise ModelFileError(f"mesh file {path} holds no triangles")
    return trimesh.Trimesh(np.asarray(src.vertices, float), np.asarray(src.faces), process=False)


def clean_scan(mesh_or_path: Any) -> trimesh.Trimesh:
    """Clean a scanned mesh: finite vertices, merged, no duplicate/degenerate/spike faces.

    Parameters
    ----------
    mesh_or_path : str, Path or trimesh.Trimesh
        An OBJ/PLY/STL file (metres) or a mesh.

    Returns
    -------
    trimesh.Trimesh
        The cleaned surface (still open; see :func:`solidify`).
    """
    raw = load_mesh(mesh_or_path)
    v = np.asarray(raw.vertices, float)
    f = np.asarray(raw.faces)
    good_v = np.isfinite(v).all(axis=1)
    f = f[good_v[f].all(axis=1)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = trimesh.Trimesh(v, f, process=True)
        mesh.update_faces(mesh.unique_faces())
        mesh.update_faces(mesh.nondegenerate_faces())
        tri = mesh.vertices[mesh.faces]
        longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
        if len(longest):
            mesh.update_faces(longest <= SPIKE_EDGE_FACTOR * np.median(longest))
        mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise ModelFileError("the mesh has no usable triangles after cleaning")
    return mesh


def surface_lattice(vertices: np.ndarray, faces: np.ndarray, spacing: float) -> np.ndarray:
    """Deterministic surface points: a lattice on every triangle, about ``spacing`` apart.

    Each triangle gets the grid spanned by its two shorter edges (from the vertex at its largest
    angle), with at most ``spacing`` between neighbours along either edge, clipped to the
    triangle.  Skinny triangles therefore get few points, unlike a uniform barycentric lattice.

    Parameters
    ----------
    vertices : (V, 3) float
    faces : (F, 3) int
    spacing : float
        Lattice step, m; every surface point lies within ``spacing`` of a returned point.

    Returns
    -------
    (P, 3) float
        The vertices and the lattice points of all triangles.
    """
    v = np.asarray(vertices, float)
    tri = v[np.asarray(faces)]
    if len(tri) == 0:
        return v.copy()
    # put the vertex opposite the longest edge first
    edge = np.linalg.norm(np.roll(tri, -1, axis=1) - np.roll(tri, 1, axis=1), axis=2)  # edge opposite vertex k
    first = np.argmax(edge, axis=1)
    order = (first[:, None] + np.arange(3)) % 3
    tri = np.take_along_axis(tri, order[:, :, None], axis=1)
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    n1 = np.maximum(1, np.ceil(np.linalg.norm(e1, axis=1) / spacing).astype(np.int64))
    n2 = np.maximum(1, np.ceil(np.linalg.norm(e2, axis=1) / spacing).astype(np.int64))
    counts = (n1 + 1) * (n2 + 1)
    face = np.repeat(np.arange(len(tri)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    i = local // (n2[face] + 1)
    j = local % (n2[face] + 1)
    uu = i / n1[face]
    vv = j / n2[face]
    keep = uu + vv <= 1.0 + 1e-9
    face, uu, vv = face[keep], uu[keep], vv[keep]
    pts = a[face] + uu[:, None] * e1[face] + vv[:, None] * e2[face]
    return np.concatenate([v, pts])


def solidify(mesh: trimesh.Trimesh, *, pitch_m: float = 0.0025, closing_m: float = 0.006) -> trimesh.Trimesh:
    """Turn an open, fragmented scan surface into a watertight solid mesh.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        A cleaned scan surface, metres.
    pitch_m : float
        Voxel edge, m.
    closing_m : float
        Gaps up to about twice this size are closed, m.

    Returns
    -------
    trimesh.Trimesh
        Watertight marching-cubes mesh of the largest solid part, Taubin-smoothed.
    """
    from skimage import measure

    if pitch_m <= 0 or closing_m < 0:
        raise InvalidParameterError(f"pitch_m must be > 0 and closing_m >= 0, got {pitch_m}, {closing_m}")
    pts = surface_lattice(mesh.vertices, mesh.faces, pitch_m * 0.5)
    r = max(1, int(round(closing_m / pitch_m)))
    pad = r + 2
    lo = pts.min(axis=0) - pad * pitch_m
    idx = np.floor((pts - lo) / pitch_m).astype(np.int64)
    occ = np.zeros(idx.max(axis=0) + pad + 1, dtype=bool)
    occ[tuple(idx.T)] = True
    structure = ndimage.generate_binary_structure(3, 1)
    closed = ndimage.binary_closing(occ, structure, iterations=r)
    filled = ndimage.binary_fill_holes(closed)
    carved = np.ones_like(closed)
    for ax in range(3):  # inside = between two surface voxels along every axis
        fwd = np.maximum.accumulate(closed, axis=ax)
        bwd = np.flip(np.maximum.accumulate(np.flip(closed, ax), axis=ax), ax)
        carved &= fwd & bwd
    solid = filled | carved
    labels, n = ndimage.label(solid)
    if n == 0:
        raise ModelFileError("the scan has no solid part after voxelisation")
    sizes = ndimage.sum_labels(solid, labels, np.arange(1, n + 1))
    solid = np.pad(labels == (int(np.argmax(sizes)) + 1), 2)
    # a slightly blurred field (no voxels touching only along an edge, so a manifold surface); the
    # level Phi(0.5 / 0.7) = 0.76 puts the surface through the centres of the boundary voxels, where
    # the scanned surface lies on average, instead of on their outer faces (half a voxel too large)
    field = ndimage.gaussian_filter(solid.astype(np.float32), sigma=0.7)
    verts, faces, _, _ = measure.marching_cubes(field, ISO_LEVEL)
    verts = (verts - 2.0) * pitch_m + lo
    out = trimesh.Trimesh(verts, faces[:, ::-1], process=True)
    trimesh.smoothing.filter_taubin(out, lamb=0.5, nu=0.53, iterations=5)
    if out.volume < 0:
        out.invert()
    return out


def _box_frame(mesh: trimesh.Trimesh, dimensions_m: Sequence[float] | None) -> trimesh.Trimesh:
    """Express ``mesh`` in its oriented-box frame, axes matched to ``dimensions_m`` and scaled to them."""
    to_box, extents = trimesh.bounds.oriented_bounds(mesh)
    m = mesh.copy()
    m.apply_transform(to_box)
    extents = np.asarray(extents, float)
    if dimensions_m is None:
        return m
    dims = np.asarray(dimensions_m, float)
    # axis j of the output (official dims order) takes the box axis with the same size rank
    perm = np.empty(3, dtype=int)
    perm[np.argsort(dims)] = np.argsort(extents)
    rot = np.zeros((3, 3))
    rot[np.arange(3), perm] = 1.0
    if np.linalg.det(rot) < 0:
        rot[2] *= -1.0
    tf = np.eye(4)
    tf[:3, :3] = rot
    m.apply_transform(tf)
    scale = np.eye(4)
    scale[:3, :3] = np.diag(dims / np.abs(rot @ extents))
    m.apply_transform(scale)
    return m


def repair_scan(
    mesh_or_path: Any,
    *,
    dimensions_m: Sequence[float] | None = None,
    model: str = "hull",
    pitch_m: float = 0.0025,
    closing_m: float = 0.006,
) -> trimesh.Trimesh:
    """Make a scanned item mesh usable: watertight, in its box frame, centred at the centre of mass.

    Parameters
    ----------
    mesh_or_path : str, Path or trimesh.Trimesh
        Scan in metres (any orientation).
    dimensions_m : (3,) float, optional
        True edge lengths; the model is scaled along its oriented bounding box to them.
    model : {"hull", "solid"}
        ``"hull"``: convex hull of the solid (convex-like items); ``"solid"``: the repaired
        non-convex solid (a ring, a dumbbell, a brush on a handle).
    pitch_m, closing_m : float
        Voxel size and gap closing of :func:`solidify`, m.

    Returns
    -------
    trimesh.Trimesh
        Watertight, positive volume, origin at the centre of mass (uniform density).
    """
    if model not in ("hull", "solid"):
        raise InvalidParameterError(f"model must be 'hull' or 'solid', got {model!r}")
    solid = solidify(clean_scan(mesh_or_path), pitch_m=pitch_m, closing_m=closing_m)
    out = solid.convex_hull if model == "hull" else solid
    out = _box_frame(out, dimensions_m)
    out.apply_translation(-out.center_mass)
    return out


def box_mesh(dimensions_m: Sequence[float]) -> trimesh.Trimesh:
    """A box of edge lengths ``dimensions_m`` (x, y, z), centred at the origin."""
    dims = np.asarray(dimensions_m, float)
    if dims.shape != (3,) or not np.all(dims > 0):
        raise InvalidParameterError(f"dimensions_m must be three positive lengths, got {dimensions_m!r}")
    return trimesh.creation.box(extents=dims)


def cylinder_mesh(dimensions_m: Sequence[float]) -> trimesh.Trimesh:
    """A cylinder for a cylinder-type item, centred at the origin.

    The two most nearly equal official dimensions span the circle (diameter = their mean), the
    third is the length; the cylinder axis is the item-frame axis of that third dimension.
    """
    dims = np.asarray(dimensions_m, float)
    if dims.shape != (3,) or not np.all(dims > 0):
        raise InvalidParameterError(f"dimensions_m must be three positive lengths, got {dimensions_m!r}")
    pairs = [(0, 1, 2), (0, 2, 1), (1, 2, 0)]
    i, j, k = min(pairs, key=lambda p: abs(dims[p[0]] - dims[p[1]]))
    cyl = trimesh.creation.cylinder(radius=0.25 * (dims[i] + dims[j]), height=dims[k], sections=CYLINDER_SECTIONS)
    if k != 2:  # cylinder axis is z: turn it onto axis k
        axis = np.zeros(3)
        axis[1 - (k == 1)] = 1.0  # k=0 -> rotate about y, k=1 -> rotate about x
        cyl.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, axis))
    return cyl


def stable_poses(mesh: trimesh.Trimesh, *, min_probability: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Resting poses of a rigid item on a horizontal floor, computed on its convex hull.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Item mesh, origin at its centre of mass.
    min_probability : float
        Poses less likely than this are dropped.

    Returns
    -------
    transforms : (P, 4, 4) float
        item2floor: the item resting on the plane z = 0 (lowest point at z = 0).
    probabilities : (P,) float
        Quasi-static probabilities (trimesh, sigma = 0), normalised to sum to 1.
    """
    hull = mesh.convex_hull
    tfs, probs = trimesh.poses.compute_stable_poses(hull, center_mass=np.zeros(3), sigma=0.0, n_samples=1)
    tfs = np.asarray(tfs, float)
    probs = np.asarray(probs, float)
    keep = probs >= min_probability
    if not keep.any():
        keep = probs == probs.max()
    tfs, probs = tfs[keep], probs[keep]
    low = np.einsum("pij,nj->pni", tfs[:, :3, :3], hull.vertices)[..., 2].min(axis=1)
    tfs[:, 2, 3] = -low  # lowest point exactly on z = 0
    return tfs, probs / probs.sum()


def load_model_archive(path: Path | str = MODEL_ARCHIVE) -> tuple[dict[str, trimesh.Trimesh], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Read the shipped models (no pickle).

    Returns
    -------
    scans : dict of str to trimesh.Trimesh
        The repaired scans, item frame.
    poses : dict of str to ((P, 4, 4) float, (P,) float)
        Stable poses and probabilities of every catalog item's model.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"item-model archive missing: {path}")
    scans: dict[str, trimesh.Trimesh] = {}
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    with np.load(path, allow_pickle=False) as data:
        for key in data.files:
            name, _, part = key.rpartition("/")
            if part == "vertices":
                scans[name] = trimesh.Trimesh(
                    data[key].astype(np.float64), data[f"{name}/faces"].astype(np.int64), process=False
                )
            elif part == "poses":
                poses[name] = (data[key].astype(np.float64), data[f"{name}/pose_probs"].astype(np.float64))
    return scans, poses
