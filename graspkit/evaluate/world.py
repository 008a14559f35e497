"""The geometry an outcome is judged in: the target item, its support and its neighbours.

A :class:`World` concatenates the target item's mesh, the support (the tote's floor and walls, or a
bare table) and the other items into one triangle soup with one ray engine (Embree through trimesh
when ``embreex`` is installed), and remembers which body each triangle belongs to.  Every ray of the
outcome model, for every pose of a batch, is cast in a single :meth:`World.cast` call; the first hit
along each ray says which body the gripper meets first.

References
----------
Thesis section 4.1.3 (the grasp is judged in the whole scene, not on the object alone) and 5.3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from ..errors import InvalidParameterError, UnknownItemError

__all__ = ["World", "make_world", "ITEM", "SUPPORT", "OTHER", "ItemProps", "item_props", "ray_intersector"]

#: Body ids of a :class:`World`'s triangles.
ITEM, SUPPORT, OTHER = 0, 1, 2
BODY_NAMES = {ITEM: "the item", SUPPORT: "the tote/floor", OTHER: "another item"}

#: Density used for the mass when neither ``mass`` nor an item weight is given (kg/m^3).  Packaged
#: warehouse goods average a few hundred kg/m^3; 500 is a middle value (see docs/evaluation.md).
DEFAULT_DENSITY = 500.0

#: Half size of the bare table used when no scene is given (m).
TABLE_HALF_SIZE = 1.0


@dataclass(frozen=True)
class ItemProps:
    """The material facts the outcome model needs about the target item.

    Attributes
    ----------
    name : str
        Item name ("" for an anonymous mesh).
    porous, deformable, flimsy, has_label : bool
        Catalog judgements (``graspkit.scene.catalog.ItemSpec``); all False for an anonymous mesh.
    weight_kg : float or None
        Official weight, if known.
    """

    name: str = ""
    porous: bool = False
    deformable: bool = False
    flimsy: bool = False
    has_label: bool = False
    weight_kg: float | None = None


def item_props(item: Any) -> tuple[ItemProps, np.ndarray | None]:
    """Material properties and item pose from a ``SceneItem``, an ``ItemSpec``, a name or None.

    Returns
    -------
    props : ItemProps
    item2world : (4, 4) float or None
        The item's pose when ``item`` is a ``SceneItem``.
    """
    if item is None:
        return ItemProps(), None
    pose = None
    spec = item
    if hasattr(item, "spec") and hasattr(item, "pose"):  # a SceneItem
        spec = item.spec
        pose = np.asarray(item.pose, dtype=np.float64)
    if isinstance(spec, str):
        try:
            from ..scene.catalog import get_item
        except ImportError as exc:  # the scene package is optional for the outcome model
            raise UnknownItemError(f"item {spec!r} given by name, but graspkit.scene is unavailable ({exc})") from None
        spec = get_item(spec)
    if isinstance(spec, ItemProps):
        return spec, pose
    weight = getattr(spec, "weight_kg", None)
    return ItemProps(
        name=str(getattr(spec, "name", "")),
        porous=bool(getattr(spec, "porous", False)),
        deformable=bool(getattr(spec, "deformable", False)),
        flimsy=bool(getattr(spec, "flimsy", False)),
        has_label=bool(getattr(spec, "has_label", False)),
        weight_kg=None if weight is None else float(weight),
    ), pose


def ray_intersector(mesh: trimesh.Trimesh) -> Any:
    """A ray engine on ``mesh``: Embree when ``embreex`` is installed, else trimesh's NumPy one.

    Both answer ``intersects_first(origins (R, 3), directions (R, 3)) -> (R,) face index or -1``.
    """
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        return RayMeshIntersector(mesh)
    except ImportError:  # no embreex on this platform: trimesh's pure-NumPy engine (slow but correct)
        from trimesh.ray.ray_triangle import RayMeshIntersector

        return RayMeshIntersector(mesh)


def _table_mesh() -> trimesh.Trimesh:
    box = trimesh.creation.box((2 * TABLE_HALF_SIZE, 2 * TABLE_HALF_SIZE, 0.02))
    box.apply_translation((0.0, 0.0, -0.01))
    return box


def _mass_properties(mesh: trimesh.Trimesh) -> tuple[np.ndarray, float]:
    """Centre of mass (3,) and volume (m^3), from the convex hull when the mesh is not watertight."""
    solid = mesh if mesh.is_watertight and mesh.volume > 0 else mesh.convex_hull
    return np.asarray(solid.center_mass, dtype=np.float64), float(abs(solid.volume))


class World:
    """Target item + support + other items, one ray engine, per-triangle body ids.

    Parameters
    ----------
    item_mesh : trimesh.Trimesh
        The target item in world coordinates (z up, floor z = 0), metres.
    support : trimesh.Trimesh or None
        Tote (floor + walls) or table; ``None`` for free space.
    others : list of trimesh.Trimesh
        The other items.
    mass : float
        Item mass (kg).
    com : (3,) float
        Item centre of mass (m, world).
    props : ItemProps
        Material flags.
    label_center : (3,) float or None
        Centre of the label sphere (world) when the item has a label.
    label_radius : float
        Radius of the label sphere (m).
    """

    def __init__(
        self,
        item_mesh: trimesh.Trimesh,
        *,
        support: trimesh.Trimesh | None,
        others: list[trimesh.Trimesh],
        mass: float,
        com: np.ndarray,
        props: ItemProps,
        label_center: np.ndarray | None = None,
        label_radius: float = 0.0,
    ) -> None:
        parts = [(item_mesh, ITEM)]
        if support is not None:
            parts.append((support, SUPPORT))
        parts += [(m, OTHER) for m in others]
        verts, faces, body = [], [], []
        offset = 0
        for m, b in parts:
            v = np.asarray(m.vertices, dtype=np.float64)
            f = np.asarray(m.faces, dtype=np.int64)
            verts.append(v)
            faces.append(f + offset)
            body.append(np.full(len(f), b, dtype=np.int8))
            offset += len(v)
        self.mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False, validate=False)
        self.body = np.concatenate(body)
        tri = self.mesh.triangles
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        nn = np.linalg.norm(normal, axis=1, keepdims=True)
        self._normals = np.where(nn > 0, normal / np.maximum(nn, 1e-300), 0.0)
        self._plane_d = np.einsum("ij,ij->i", self._normals, tri[:, 0])
        self._engine = ray_intersector(self.mesh)
        self.item_mesh = item_mesh
        self.mass = float(mass)
        self.com = np.asarray(com, dtype=np.float64)
        self.props = props
        self.label_center = None if label_center is None else np.asarray(label_center, dtype=np.float64)
        self.label_radius = float(label_radius)
        #: Height of the floor (the scene contract puts the tote's inner floor at z = 0).
        self.floor_z = 0.0 if support is not None else -np.inf

    def cast(self, origins: np.ndarray, directions: np.ndarray, *, normals: bool = True
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """First hits of many rays.

        Parameters
        ----------
        origins, directions : (..., 3) float
            Ray origins (m) and unit directions, any leading shape.
        normals : bool
            Also return the hit normals.

        Returns
        -------
        dist : (...) float
            Distance to the first hit along the ray (m); ``inf`` on a miss.
        body : (...) int
            :data:`ITEM`, :data:`SUPPORT` or :data:`OTHER`; -1 on a miss.
        normal : (..., 3) float or None
            Unit face normal at the hit, turned to face the ray (``normal . direction <= 0``); 0 on a miss.
        """
        shape = origins.shape[:-1]
        o = origins.reshape(-1, 3)
        d = directions.reshape(-1, 3)
        if not len(o):
            return (np.full(shape, np.inf), np.full(shape, -1, dtype=np.int64),
                    np.zeros(shape + (3,)) if normals else None)
        tri = self._first(o, d)
        miss = tri < 0
        f = np.where(miss, 0, tri)
        n = self._normals[f]
        dn = np.einsum("ij,ij->i", d, n)
        # distance to the hit triangle's plane in float64 (Embree works in float32)
        t = (self._plane_d[f] - np.einsum("ij,ij->i", o, n)) / np.where(np.abs(dn) > 1e-12, dn, 1e-12)
        dist = np.where(miss, np.inf, np.maximum(t, 0.0))
        body = np.where(miss, -1, self.body[f]).astype(np.int64)
        normal = None
        if normals:
            normal = n * np.where(miss, 0.0, np.where(dn > 0, -1.0, 1.0))[:, None]
            normal = normal.reshape(shape + (3,))
        return dist.reshape(shape), body.reshape(shape), normal

    def _first(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Index of the first triangle each ray hits (-1 on a miss); directions are unit already."""
        wrap = getattr(self._engine, "_scene", None)
        if wrap is not None and hasattr(wrap, "run"):  # Embree: skip trimesh's re-normalisation copy
            return np.asarray(wrap.run(o.astype(np.float32), d.astype(np.float32)), dtype=np.int64)
        return np.asarray(self._engine.intersects_first(o, d), dtype=np.int64)

    def in_label(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(..., 3)`` lie on the item's label patch (all False without a label)."""
        if self.label_center is None or not self.props.has_label:
            return np.zeros(points.shape[:-1], dtype=bool)
        return np.linalg.norm(points - self.label_center, axis=-1) <= self.label_radius


def _label_center(item_mesh: trimesh.Trimesh, name: str, item2world: np.ndarray | None, com: np.ndarray) -> np.ndarray:
    """A fixed point on the item's surface where its label sits, chosen from the item's name.

    The direction is drawn once per name (crc32 seed) in the item frame, so the label moves with the
    item.  The centre is where a ray from the centre of mass along that direction leaves the item's
    surface: large faces are hit the most often, as labels are on packages.
    """
    import zlib

    rng = np.random.default_rng(zlib.crc32(name.encode()) if name else 0)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    R = np.eye(3) if item2world is None else item2world[:3, :3]
    d_world = R @ d
    far = com + d_world * (2 * float(item_mesh.scale) + 1.0)
    # cast from outside back towards the centre of mass: the first hit is the outer surface
    engine = ray_intersector(item_mesh)
    tri = np.asarray(engine.intersects_first(far[None], -d_world[None]), dtype=np.int64)[0]
    if tri < 0:
        v = np.asarray(item_mesh.vertices, dtype=np.float64)
        return v[np.argmax((v - com) @ d_world)]
    v0 = item_mesh.triangles[tri, 0]
    n = item_mesh.face_normals[tri]
    t = np.dot(v0 - far, n) / np.dot(-d_world, n)
    return far - t * d_world


def _scene_parts(scene: Any, index: int) -> tuple[trimesh.Trimesh | None, list[trimesh.Trimesh]]:
    support = None
    tote = getattr(scene, "tote", None)
    if tote is not None:
        support = tote.meshes()
    others = [it.mesh for j, it in enumerate(scene.items) if j != index]
    if support is None:
        support = _table_mesh()
    return support, others


def _find_index(scene: Any, mesh: trimesh.Trimesh | None, item: Any) -> int | None:
    items = list(scene.items)
    for j, it in enumerate(items):
        if item is not None and it is item:
            return j
    for j, it in enumerate(items):
        if mesh is not None and it.mesh is mesh:
            return j
    if mesh is not None:
        c = np.asarray(mesh.bounds).mean(axis=0)
        for j, it in enumerate(items):
            if np.allclose(np.asarray(it.mesh.bounds).mean(axis=0), c, atol=1e-6):
                return j
    return None


def make_world(
    mesh: trimesh.Trimesh | None = None,
    *,
    scene: Any = None,
    item: Any = None,
    item_index: int | None = None,
    mass: float | None = None,
    label_radius: float = 0.03,
) -> World:
    """Build the :class:`World` an outcome is judged in.

    Parameters
    ----------
    mesh : trimesh.Trimesh, optional
        Target item in world coordinates.  Optional when ``scene`` and ``item_index`` are given.
    scene : graspkit.scene.Scene, optional
        Tote and other items; ``None`` means a bare table (floor at z = 0).
    item : SceneItem, ItemSpec, str or None
        Where the material flags, the weight and the item frame come from.
    item_index : int, optional
        Index of the target in ``scene.items``.
    mass : float, optional
        Mass (kg); overrides the item's weight.  Without either, ``DEFAULT_DENSITY`` times the volume.
    label_radius : float
        Radius of the label patch (m) for items flagged ``has_label``.
    """
    if scene is not None:
        if item_index is None:
            item_index = _find_index(scene, mesh, item)
        if item_index is not None:
            if not 0 <= item_index < len(scene.items):
                raise InvalidParameterError(f"item_index must be in [0, {len(scene.items) - 1}], got {item_index}")
            target = scene.items[item_index]
            mesh = target.mesh if mesh is None else mesh
            item = target if item is None else item
        support, others = _scene_parts(scene, -1 if item_index is None else item_index)
    else:
        support, others = _table_mesh(), []
    if mesh is None:
        raise InvalidParameterError("grasp outcome needs the item mesh, or a scene and an item_index")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InvalidParameterError(f"mesh must be a non-empty trimesh.Trimesh, got {type(mesh).__name__}")
    props, item2world = item_props(item)
    com_mesh, volume = _mass_properties(mesh)
    com = com_mesh if item2world is None else item2world[:3, 3]
    if mass is None:
        mass = props.weight_kg if props.weight_kg is not None else DEFAULT_DENSITY * volume
    if not np.isfinite(mass) or mass < 0:
        raise InvalidParameterError(f"mass must be a finite non-negative number of kg, got {mass}")
    label_center = _label_center(mesh, props.name, item2world, com) if props.has_label else None
    return World(mesh, support=support, others=others, mass=float(mass), com=com, props=props,
                 label_center=label_center, label_radius=label_radius)
