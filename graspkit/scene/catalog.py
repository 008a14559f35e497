"""The ARC'17 item catalog: official data, gripper compatibility, material flags and item models.

References
----------
Thesis Table 4.1 (items and gripper compatibility), Table 4.6 (items with no grasping scenario),
section 5.3 (labels, bumps and thin material as failure causes); docs/scenes.md.
"""

from __future__ import annotations

import difflib
import json
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import trimesh

from ..errors import InvalidParameterError, UnknownItemError
from .meshes import box_mesh, cylinder_mesh, load_mesh, load_model_archive, repair_scan, stable_poses

__all__ = [
    "ItemSpec",
    "CATALOG_PATH",
    "load_catalog",
    "get_item",
    "item_mesh",
    "item_stable_poses",
    "scan_mesh",
    "register_item",
    "unregister_item",
    "item_names",
]

#: The shipped catalog (JSON, no pickle).
CATALOG_PATH = Path(__file__).resolve().parents[1] / "data" / "items_arc2017.json"

_FLAGS = ("porous", "deformable", "flimsy", "has_label")


@dataclass(frozen=True)
class ItemSpec:
    """One item: official data, Table 4.1 compatibility, material flags and its model.

    Attributes
    ----------
    name : str
        Official ARC'17 name (``"expo_eraser"``).
    type : str
        ``book``, ``box``, ``cylinder``, ``deformable``, ``clamshell``, ``wrapped``, ``other``
        (or ``user`` for registered items).
    dimensions_m : (3,) float
        Official edge lengths, m (the item frame's x, y, z extents).
    weight_kg : float
        Official weight, kg.
    pincher, vacuum : bool
        Thesis Table 4.1: graspable by the two-finger Pincher / the vacuum cup.
    no_grasp_reason : str or None
        Thesis Table 4.6 reason when the item has no grasping scenario.
    porous, deformable, flimsy, has_label : bool
        Documented judgements (reasons in :attr:`flag_reasons`).
    shape : str
        The model used: ``"mesh"`` (repaired scan or user mesh), ``"box"`` or ``"cylinder"``.
    mesh_path : str or None
        Scanned mesh relative to the shared data folder, or a user mesh file.
    official_name : str
        Long name of Table 4.1.
    scan_model : str or None
        ``"hull"`` or ``"solid"`` for scanned items (see :func:`graspkit.scene.meshes.repair_scan`).
    scan_scaled : bool
        The scan is scaled to the official dimensions (False: kept at its scanned size).
    notes : tuple of (str, str)
        ``(flag, reason)`` pairs and other notes.
    """

    name: str
    type: str
    dimensions_m: tuple[float, float, float]
    weight_kg: float
    pincher: bool
    vacuum: bool
    no_grasp_reason: str | None
    porous: bool
    deformable: bool
    flimsy: bool
    has_label: bool
    shape: str
    mesh_path: str | None
    official_name: str = ""
    scan_model: str | None = None
    scan_scaled: bool = True
    notes: tuple[tuple[str, str], ...] = field(default=(), compare=False)

    @property
    def flag_reasons(self) -> dict[str, str]:
        """``{flag: one-line reason}`` for the flags that are set (and other notes)."""
        return dict(self.notes)

    @property
    def scan_dimensions_m(self) -> tuple[float, float, float] | None:
        """Dimensions a scan is scaled to, or None when it keeps its scanned size."""
        return self.dimensions_m if self.scan_scaled else None

    @property
    def graspable(self) -> bool:
        """Some gripper of Table 4.1 can lift it and Table 4.6 does not exclude it."""
        return (self.pincher or self.vacuum) and self.no_grasp_reason is None


_LOCK = threading.RLock()
_BASE: dict[str, ItemSpec] | None = None
_USER: dict[str, ItemSpec] = {}
_USER_MESHES: dict[str, trimesh.Trimesh] = {}
_MESHES: dict[str, trimesh.Trimesh] = {}
_POSES: dict[str, tuple[np.ndarray, np.ndarray]] = {}
_ARCHIVE: tuple[dict[str, trimesh.Trimesh], dict[str, tuple[np.ndarray, np.ndarray]]] | None = None


def _spec_from_record(rec: Mapping[str, Any]) -> ItemSpec:
    notes = tuple((k[: -len("_reason")], str(v)) for k, v in rec.items() if k.endswith("_reason") and k != "no_grasp_reason")
    if rec.get("scan_note"):
        notes = notes + (("scan", str(rec["scan_note"])),)
    return ItemSpec(
        name=str(rec["name"]),
        type=str(rec["type"]),
        dimensions_m=tuple(float(x) for x in rec["dimensions_m"]),  # type: ignore[arg-type]
        weight_kg=float(rec["weight_kg"]),
        pincher=bool(rec["pincher"]),
        vacuum=bool(rec["vacuum"]),
        no_grasp_reason=rec.get("no_grasp_reason"),
        porous=bool(rec["porous"]),
        deformable=bool(rec["deformable"]),
        flimsy=bool(rec["flimsy"]),
        has_label=bool(rec["has_label"]),
        shape=str(rec["shape"]),
        mesh_path=rec.get("mesh_path"),
        official_name=str(rec.get("official_name", rec["name"])),
        scan_model=rec.get("scan_model"),
        scan_scaled=bool(rec.get("scan_scaled", True)),
        notes=notes,
    )


def _base() -> dict[str, ItemSpec]:
    global _BASE
    with _LOCK:
        if _BASE is None:
            doc = json.loads(CATALOG_PATH.read_text(encoding="utf-8"))
            _BASE = {rec["name"]: _spec_from_record(rec) for rec in doc["items"]}
        return _BASE


def load_catalog(*, include_registered: bool = True) -> dict[str, ItemSpec]:
    """All items: the 40 ARC'17 items of ``graspkit/data/items_arc2017.json`` plus registered ones.

    Returns
    -------
    dict of str to ItemSpec
        A fresh dict (mutating it does not change the catalog), in catalog order.

    References
    ----------
    Thesis Table 4.1.
    """
    out = dict(_base())
    if include_registered:
        out.update(_USER)
    return out


def item_names(*, include_registered: bool = True) -> list[str]:
    """Names of the catalog items, in catalog order."""
    return list(load_catalog(include_registered=include_registered))


def get_item(name: str | ItemSpec) -> ItemSpec:
    """The :class:`ItemSpec` of ``name``.

    Raises
    ------
    UnknownItemError
        The name is not in the catalog; the message lists close matches.
    """
    if isinstance(name, ItemSpec):
        return name
    catalog = load_catalog()
    if not isinstance(name, str) or name not in catalog:
        close = difflib.get_close_matches(str(name), list(catalog), n=4, cutoff=0.5)
        hint = f"; did you mean {', '.join(close)}?" if close else f"; known items: {', '.join(catalog)}"
        raise UnknownItemError(f"unknown item {name!r}{hint}")
    return catalog[name]


def _archive() -> tuple[dict[str, trimesh.Trimesh], dict[str, tuple[np.ndarray, np.ndarray]]]:
    global _ARCHIVE
    with _LOCK:
        if _ARCHIVE is None:
            _ARCHIVE = load_model_archive()
        return _ARCHIVE


def _model(spec: ItemSpec) -> trimesh.Trimesh:
    """The cached (shared, do not mutate) model of an item, item frame, origin at the centre of mass."""
    with _LOCK:
        cached = _MESHES.get(spec.name)
        if cached is not None:
            return cached
        if spec.name in _USER_MESHES:
            mesh = _USER_MESHES[spec.name]
        elif spec.shape == "mesh":
            mesh = _archive()[0][spec.name].copy()
        elif spec.shape == "cylinder":
            mesh = cylinder_mesh(spec.dimensions_m)
        else:
            mesh = box_mesh(spec.dimensions_m)
        mesh.metadata["name"] = spec.name
        _ = mesh.convex_hull  # warm trimesh's caches once
        _MESHES[spec.name] = mesh
        return mesh


def item_mesh(name_or_spec: str | ItemSpec) -> trimesh.Trimesh:
    """The item model in its item frame: watertight, origin at the centre of mass.

    Parameters
    ----------
    name_or_spec : str or ItemSpec
        A catalog item.

    Returns
    -------
    trimesh.Trimesh
        A copy (safe to modify): the repaired scan where the item has one, else a box or a
        cylinder of the official dimensions, or the registered user mesh.
    """
    return _model(get_item(name_or_spec)).copy()


def scan_mesh(name_or_spec: str | ItemSpec) -> trimesh.Trimesh:
    """The repaired scan of a scanned ARC'17 item (a copy), even where a primitive is its model.

    Raises
    ------
    UnknownItemError
        The item has no scan.
    """
    spec = get_item(name_or_spec)
    scans = _archive()[0]
    if spec.name not in scans:
        raise UnknownItemError(f"item {spec.name!r} has no scanned mesh; scanned items: {sorted(scans)}")
    return scans[spec.name].copy()


def item_stable_poses(name_or_spec: str | ItemSpec) -> tuple[np.ndarray, np.ndarray]:
    """Cached stable resting poses of an item on a floor (see :func:`~.meshes.stable_poses`).

    Returns
    -------
    transforms : (P, 4, 4) float
        item2floor, lowest point on z = 0, centre of mass above the origin.
    probabilities : (P,) float
        Summing to 1.
    """
    spec = get_item(name_or_spec)
    with _LOCK:
        if spec.name not in _POSES:
            shipped = None if spec.name in _USER else _archive()[1].get(spec.name)
            _POSES[spec.name] = shipped if shipped is not None else stable_poses(_model(spec))
        tfs, probs = _POSES[spec.name]
    return tfs.copy(), probs.copy()


def register_item(
    name: str,
    mesh_or_path: Any,
    *,
    weight_kg: float,
    pincher: bool = False,
    vacuum: bool = False,
    repair: bool = False,
    item_type: str = "user",
    **flags: Any,
) -> ItemSpec:
    """Register a user item from a mesh file or a trimesh, with a few properties.

    Parameters
    ----------
    name : str
        New item name (must not shadow an ARC'17 item).
    mesh_or_path : str, Path or trimesh.Trimesh
        The item's mesh in metres.  It is centred at its centre of mass.
    weight_kg : float
        Weight, kg (> 0).
    pincher, vacuum : bool
        Which grippers can lift it.
    repair : bool
        Run :func:`~.meshes.repair_scan` (``model="solid"``) on it, for noisy scans.
    item_type : str
        Free-form item type (``ItemSpec.type``).
    **flags
        ``porous``, ``deformable``, ``flimsy``, ``has_label`` (bool), ``no_grasp_reason`` (str),
        and ``<flag>_reason`` strings.

    Returns
    -------
    ItemSpec
        The registered spec; :func:`get_item`, :func:`item_mesh` and ``make_scene`` know it.
    """
    if not isinstance(name, str) or not name:
        raise InvalidParameterError("item name must be a non-empty string")
    if name in _base():
        raise InvalidParameterError(f"item name {name!r} is an ARC'17 item; choose another name")
    if not (np.isfinite(weight_kg) and weight_kg > 0):
        raise InvalidParameterError(f"weight_kg must be > 0, got {weight_kg!r}")
    allowed = set(_FLAGS) | {f"{f}_reason" for f in _FLAGS} | {"no_grasp_reason"}
    unknown = set(flags) - allowed
    if unknown:
        raise InvalidParameterError(f"unknown item properties {sorted(unknown)}; allowed: {sorted(allowed)}")
    if repair:
        mesh = repair_scan(mesh_or_path, model="solid")
    else:
        mesh = load_mesh(mesh_or_path)
        mesh.merge_vertices()
        mesh.update_faces(mesh.nondegenerate_faces())
        mesh.remove_unreferenced_vertices()
        if len(mesh.faces) == 0 or not np.isfinite(mesh.vertices).all():
            raise InvalidParameterError(f"item {name!r}: the mesh has no finite triangles")
        centre = mesh.center_mass if mesh.is_volume else mesh.convex_hull.center_mass
        mesh.apply_translation(-centre)
    ext = np.asarray(mesh.extents, float)
    path = None if isinstance(mesh_or_path, trimesh.Trimesh) else str(mesh_or_path)
    notes = tuple((k[: -len("_reason")], str(v)) for k, v in flags.items() if k.endswith("_reason") and k != "no_grasp_reason")
    spec = ItemSpec(
        name=name,
        type=str(item_type),
        dimensions_m=(float(ext[0]), float(ext[1]), float(ext[2])),
        weight_kg=float(weight_kg),
        pincher=bool(pincher),
        vacuum=bool(vacuum),
        no_grasp_reason=flags.get("no_grasp_reason"),
        porous=bool(flags.get("porous", False)),
        deformable=bool(flags.get("deformable", False)),
        flimsy=bool(flags.get("flimsy", False)),
        has_label=bool(flags.get("has_label", False)),
        shape="mesh",
        mesh_path=path,
        official_name=name,
        notes=notes,
    )
    with _LOCK:
        _USER[name] = spec
        _USER_MESHES[name] = mesh
        _MESHES.pop(name, None)
        _POSES.pop(name, None)
    _forget_placement(name)
    return spec


def _forget_placement(name: str) -> None:
    """Clear the scene module's per-item placement cache, if it is loaded."""
    import sys

    scene_mod = sys.modules.get(__name__.rsplit(".", 1)[0] + ".scene")
    if scene_mod is not None:
        scene_mod._forget(name)


def unregister_item(name: str) -> None:
    """Forget a registered user item (ARC'17 items cannot be removed)."""
    with _LOCK:
        if name not in _USER:
            raise UnknownItemError(f"{name!r} is not a registered user item; registered: {sorted(_USER)}")
        for store in (_USER, _USER_MESHES, _MESHES, _POSES):
            store.pop(name, None)  # type: ignore[attr-defined]
    _forget_placement(name)
