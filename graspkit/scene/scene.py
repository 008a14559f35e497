"""Scenes: items in random stable resting poses in a tote, alone or in clutter.

Placement is a heightmap drop.  Each item gets a stable resting pose of its convex hull (sampled by
its quasi-static probability) and a random yaw.  It is then lowered straight down at a random
position, whose footprint lies fully inside the tote, until its lowest surface point in some
grid column meets the top of what is already there (the floor or earlier items), plus a small
clearance.  Every earlier item lies below the new one in every shared column, so no two items
interpenetrate.  Of several candidate positions, a steady drop (centre of mass over the contact
cells' convex hull) with the lowest centre of mass is kept, as items settle in low spots; items
with the largest footprints are dropped first.  (No physics engine or FCL is needed: the
heightmap guarantees separation by construction.)

References
----------
Thesis section 4.1.3 (isolated items as handed over by the vision pipeline) and 4.1 (the stow
task's tote of 20 items); docs/scenes.md.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
import trimesh

from ..errors import InvalidParameterError, UnknownItemError
from .._validate import as_rng
from .catalog import ItemSpec, _model, get_item, item_names, item_stable_poses
from .meshes import surface_lattice
from .tote import ARC_TOTE, HEAP_ABOVE_RIM_M, Tote

__all__ = ["SceneItem", "Scene", "PlacementParams", "make_scene"]


@dataclass(frozen=True)
class PlacementParams:
    """Parameters of the heightmap drop.

    Attributes
    ----------
    cell_m : float
        Heightmap cell, m.
    clearance_m : float
        Vertical gap left between a dropped item and what it rests on, m (the floor gets none).
    wall_margin_m : float
        Gap between an item's footprint and the tote walls, m.
    candidates : int
        Random positions tried per item in clutter; the lowest drop wins.
    max_tries : int
        Pose and yaw redraws before an item is declared not to fit.
    settle_tries : int
        After this many poses without a steady spot below the rim, the best drop found so far
        (unsteady or above the rim) is taken.
    overfill_m : float
        In clutter, an item that finds no spot below the rim may heap up to this far above it
        (still inside the walls in x and y); spots below the rim are always preferred.
    support_tol_m : float
        A footprint cell within ``clearance_m`` + this of what lies below counts as a contact; a
        drop is steady when the centre of mass lies over the contacts' convex hull (no slack).  Steady drops are preferred; an unsteady one is
        used only if no steady one is found.
    """

    cell_m: float = 0.003
    clearance_m: float = 0.001
    wall_margin_m: float = 0.005
    candidates: int = 12
    max_tries: int = 60
    support_tol_m: float = 0.002
    overfill_m: float = HEAP_ABOVE_RIM_M
    settle_tries: int = 15


@dataclass
class SceneItem:
    """An item placed in a scene.

    Attributes
    ----------
    name : str
        Catalog name.
    spec : ItemSpec
        Its catalog entry.
    mesh : trimesh.Trimesh
        The item model in the WORLD frame.
    pose : (4, 4) float
        item2world (item frame: origin at the centre of mass).
    label : int
        1-based label used in rendered label images (0 = tote / background).
    """

    name: str
    spec: ItemSpec
    mesh: trimesh.Trimesh
    pose: np.ndarray
    label: int

    @property
    def center_mass(self) -> np.ndarray:
        """``(3,)`` centre of mass in the world frame, m."""
        return self.pose[:3, 3].copy()


@dataclass
class Scene:
    """Items in a tote (or on a bare floor when ``tote`` is None), world frame z up, floor z = 0."""

    items: list[SceneItem]
    tote: Tote | None = ARC_TOTE
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    _lock: Any = field(default_factory=threading.Lock, repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.items)

    def item(self, name_or_index: str | int) -> SceneItem:
        """An item by list index or by name (the first with that name)."""
        if isinstance(name_or_index, (int, np.integer)):
            if not -len(self.items) <= int(name_or_index) < len(self.items):
                raise InvalidParameterError(f"item index {name_or_index} out of range [0, {len(self.items)})")
            return self.items[int(name_or_index)]
        for it in self.items:
            if it.name == name_or_index:
                return it
        raise UnknownItemError(f"no item {name_or_index!r} in the scene; it holds {[it.name for it in self.items]}")

    def by_label(self, label: int) -> SceneItem:
        """The item with rendered label ``label``."""
        for it in self.items:
            if it.label == int(label):
                return it
        raise InvalidParameterError(f"no item with label {label}; labels: {[it.label for it in self.items]}")

    def obstacles(self, exclude: int | None = None) -> trimesh.Trimesh | None:
        """The tote and every item except list index ``exclude``, as one world-frame mesh (None if empty)."""
        parts = [] if self.tote is None else [self.tote_mesh()]
        parts += [it.mesh for i, it in enumerate(self.items) if exclude is None or i != exclude % max(len(self.items), 1)]
        if not parts:
            return None
        return trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0].copy()

    def remove(self, index: int) -> "Scene":
        """A new scene without list item ``index``; labels of the others are kept, nothing re-settles."""
        self.item(index)
        keep = [it for i, it in enumerate(self.items) if i != index % len(self.items)]
        return Scene(keep, self.tote)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record: the tote and each item's name, label and item2world pose."""
        tote = None
        if self.tote is not None:
            t = self.tote
            tote = {"name": t.name, "inner_size": list(t.inner_size), "wall_thickness": t.wall_thickness,
                    "floor_thickness": t.floor_thickness, "source": t.source}
        return {
            "tote": tote,
            "items": [{"name": it.name, "label": it.label, "pose": it.pose.tolist()} for it in self.items],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Scene":
        """Rebuild a scene from :meth:`to_dict` (item models come from the catalog)."""
        t = data.get("tote")
        tote = None if t is None else Tote(tuple(t["inner_size"]), t["wall_thickness"], t["floor_thickness"],
                                           t.get("name", "tote"), t.get("source", ""))
        items = []
        for rec in data["items"]:
            spec = get_item(rec["name"])
            pose = np.asarray(rec["pose"], float)
            if pose.shape != (4, 4):
                raise InvalidParameterError(f"item {rec['name']!r}: pose must be 4x4, got shape {pose.shape}")
            mesh = _model(spec).copy()
            mesh.apply_transform(pose)
            mesh.metadata["name"] = spec.name
            items.append(SceneItem(spec.name, spec, mesh, pose, int(rec["label"])))
        return cls(items, tote)

    def cached(self, key: str, build: Callable[[], Any]) -> Any:
        """A value derived from this scene's geometry, built once by ``build()`` and kept with it.

        For engines built on :meth:`combined` (e.g. a ray engine) that several steps reuse.  Safe
        from several threads: ``build`` runs outside the scene's lock, the first value stored wins.
        """
        with self._lock:
            if key in self._cache:
                return self._cache[key]
        value = build()
        with self._lock:
            return self._cache.setdefault(key, value)

    def tote_mesh(self) -> trimesh.Trimesh:
        """The tote geometry (cached)."""
        if self.tote is None:
            raise InvalidParameterError("this scene has no tote")
        with self._lock:
            if "tote" not in self._cache:
                self._cache["tote"] = self.tote.meshes()
            return self._cache["tote"]

    def combined(self) -> tuple[trimesh.Trimesh, np.ndarray]:
        """All geometry as one mesh and the ``(F,)`` int label of every face (0 = tote), cached.

        A bare-floor scene (``tote=None``) gets a 4 x 4 m floor slab below z = 0, label 0.
        """
        with self._lock:
            if "combined" not in self._cache:
                if self.tote is not None:
                    base = self.tote.meshes()
                else:
                    base = trimesh.creation.box(extents=(4.0, 4.0, 0.01))
                    base.apply_translation((0, 0, -0.005))
                parts = [base] + [it.mesh for it in self.items]
                labels = np.concatenate(
                    [np.zeros(len(base.faces), np.int32)]
                    + [np.full(len(it.mesh.faces), it.label, np.int32) for it in self.items]
                )
                mesh = trimesh.util.concatenate(parts)
                self._cache["combined"] = (mesh, labels)
            return self._cache["combined"]


# -- item columns per stable pose, cached ---------------------------------------------------------
_CACHE_LOCK = threading.Lock()
_COLUMNS: dict[tuple[str, int, float], tuple[np.ndarray, np.ndarray, np.ndarray, float, float]] = {}


def _forget(name: str) -> None:
    """Drop the cached columns of an item (its model changed)."""
    with _CACHE_LOCK:
        for key in [k for k in _COLUMNS if k[0] == name]:
            del _COLUMNS[key]


def _rest_columns(spec: ItemSpec, index: int, rest: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """An item in stable pose ``index`` as vertical columns on a 0.6-cell grid (cached, float32).

    Returns column centres ``(M, 2)`` (x, y relative to the centre of mass, m), their lowest and
    highest surface point ``(M,)`` (z above the item's lowest point), the centre of mass height
    above the lowest point and the item's height, m.
    """
    key = (spec.name, int(index), float(cell))
    with _CACHE_LOCK:
        hit = _COLUMNS.get(key)
    if hit is not None:
        return hit
    mesh = _model(spec)
    pts = rotate(surface_lattice(mesh.vertices, mesh.faces, cell * 0.5), rest[:3, :3])  # every bin gets points
    zmin = pts[:, 2].min()
    z = pts[:, 2] - zmin
    # bins of 0.6 cell: rotated by any yaw, every cell under the item still gets a column
    ij = np.floor(pts[:, :2] / (cell * 0.6)).astype(np.int64)
    ij -= ij.min(axis=0)
    width = int(ij[:, 1].max()) + 1
    flat = ij[:, 0] * width + ij[:, 1]
    uniq, inv = np.unique(flat, return_inverse=True)
    lo = np.full(len(uniq), np.inf)
    hi = np.full(len(uniq), -np.inf)
    np.minimum.at(lo, inv, z)
    np.maximum.at(hi, inv, z)
    cnt = np.bincount(inv)
    sx = np.bincount(inv, weights=pts[:, 0]) / cnt
    sy = np.bincount(inv, weights=pts[:, 1]) / cnt
    f32 = np.float32
    out = (np.column_stack([sx, sy]).astype(f32), lo.astype(f32), hi.astype(f32), float(-zmin), float(z.max()))
    with _CACHE_LOCK:
        _COLUMNS[key] = out
    return out


def _yaw(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    r = np.eye(4)
    r[:2, :2] = [[c, -s], [s, c]]
    return r


def rotate(vectors: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """``vectors @ rot.T`` for ``(N, 3)`` arrays without BLAS (a skinny matmul is slow when threaded)."""
    v = np.asarray(vectors, float)
    return v[:, 0:1] * rot[:, 0] + v[:, 1:2] * rot[:, 1] + v[:, 2:3] * rot[:, 2]


def _footprint(xy: np.ndarray, zlo: np.ndarray, zhi: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bottom and top maps of columns (world x, y; z above the item's lowest point) on a grid aligned to the origin.

    Returns the ``(2,)`` integer index of the first cell and ``(h, w)`` bottom / top maps
    (+inf / -inf where no column falls).
    """
    ij = np.floor(xy / cell).astype(np.int64)
    i0 = ij.min(axis=0)
    ij -= i0
    shape = tuple(ij.max(axis=0) + 1)
    flat = ij[:, 0] * shape[1] + ij[:, 1]
    bottom = np.full(shape[0] * shape[1], np.inf)
    top = np.full(shape[0] * shape[1], -np.inf)
    np.minimum.at(bottom, flat, zlo)
    np.maximum.at(top, flat, zhi)
    return i0, bottom.reshape(shape), top.reshape(shape)


def _supported(window: np.ndarray, bottom: np.ndarray, lift: float, com: np.ndarray, params: "PlacementParams") -> bool:
    """Whether the centre of mass lies over the convex hull of the contact cells (within a cell).

    ``window`` is the (undilated) top map under the item's footprint, ``bottom`` its underside (+inf where
    empty) lifted by ``lift``; contacts are cells within ``clearance + support_tol_m`` of touching.
    ``com`` is the centre of mass in footprint cell units.
    """
    gap = bottom + lift - window
    ij = np.argwhere(gap <= params.clearance_m + params.support_tol_m) + 0.5
    if len(ij) == 0:
        return False
    d = ij - com
    if len(ij) < 3 or np.linalg.matrix_rank(d - d.mean(axis=0), tol=1e-6) < 2:
        # a point or a line of contacts: the centre of mass must be over it
        if len(ij) == 1:
            return bool(np.hypot(*d[0]) <= 1.0)
        a, b = ij[np.argmin(ij @ (ij[-1] - ij[0]))], ij[np.argmax(ij @ (ij[-1] - ij[0]))]
        t = np.clip(np.dot(com - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0.0, 1.0)
        return bool(np.hypot(*(a + t * (b - a) - com)) <= 1.0)
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(ij)
    except QhullError:
        return False
    # signed distances of the centre of mass to the hull's edges (negative inside), in cells
    return bool(np.max(hull.equations[:, :2] @ com + hull.equations[:, 2]) <= 0.0)


def _dilate(top: np.ndarray) -> np.ndarray:
    """3 x 3 maximum filter: a conservative top map against sampling gaps between cells."""
    from scipy import ndimage

    return ndimage.maximum_filter(top, size=3, mode="nearest")


def _resolve_items(items: Sequence[str] | str | int, rng: np.random.Generator) -> list[ItemSpec]:
    if isinstance(items, (int, np.integer)) and not isinstance(items, bool):
        if items < 1:
            raise InvalidParameterError(f"a scene needs at least one item, got {items}")
        names = item_names(include_registered=False)
        picks = rng.choice(len(names), size=int(items), replace=int(items) > len(names))
        return [get_item(names[i]) for i in picks]
    if isinstance(items, (str, ItemSpec)):
        return [get_item(items)]
    specs = [get_item(n) for n in items]
    if not specs:
        raise InvalidParameterError("make_scene needs at least one item name")
    return specs


def make_scene(
    items: Sequence[str] | str | int,
    *,
    rng: None | int | np.random.Generator = None,
    tote: Tote | None = ARC_TOTE,
    clutter: bool = False,
    params: PlacementParams = PlacementParams(),
) -> Scene:
    """Build a scene: items in random stable resting poses, positions and yaws.

    Parameters
    ----------
    items : str, list of str or int
        One item name, several names, or a number of items drawn at random from the catalog.
    rng : None, int or numpy Generator
        Seed; the same seed gives the same scene.
    tote : Tote or None
        Container (floor at z = 0, centred at the origin); None = a bare floor, positions within
        0.3 m of the origin.
    clutter : bool
        Drop the items on top of one another (heightmap drop, several candidate spots, the lowest
        kept).  Several names imply clutter.
    params : PlacementParams
        Grid, clearance and retry settings.

    Returns
    -------
    Scene
        Items with labels 1..n in the order given (in clutter they are dropped largest footprint
        first, so that the big ones end up low, as when a tote is packed).

    Raises
    ------
    InvalidParameterError
        An item whose footprint cannot fit inside the tote.

    References
    ----------
    Thesis section 4.1.3.
    """
    gen = as_rng(rng)
    specs = _resolve_items(items, gen)
    if tote is not None:
        lo, hi = tote.inner_bounds[0, :2], tote.inner_bounds[1, :2]
    else:
        lo, hi = np.array([-0.3, -0.3]), np.array([0.3, 0.3])
    lo = lo + params.wall_margin_m
    hi = hi - params.wall_margin_m
    cell = params.cell_m
    # global top map: cell (i, j) covers [g0 + (i, j) * cell, g0 + (i + 1, j + 1) * cell)
    g0 = np.floor(lo / cell).astype(np.int64) - 2
    g1 = np.ceil(hi / cell).astype(np.int64) + 2
    top_map = np.zeros(tuple(g1 - g0))
    candidates = params.candidates if (clutter or len(specs) > 1) else 1
    rim = tote.inner_size[2] if tote is not None else np.inf
    placed: list[SceneItem] = []
    # drop the largest footprints first (they fit only low in the tote); labels follow the given order
    order = sorted(range(len(specs)), key=lambda i: -sorted(specs[i].dimensions_m)[1] * sorted(specs[i].dimensions_m)[2])
    for k in order:
        spec = specs[k]
        tfs, probs = item_stable_poses(spec)
        support = _dilate(top_map) if placed else top_map
        low_cdf = None
        if placed and candidates > 1:  # room left per cell, cubed: where the heap is low
            room = np.clip((rim if np.isfinite(rim) else support.max() + 0.1) - support, 0.0, None) ** 3
            low_cdf = np.cumsum(room.ravel()) if room.sum() > 0 else None
        best: tuple[tuple[bool, bool, float], np.ndarray, tuple] | None = None
        worst_height = np.inf
        feasible = 0
        for tries in range(1, params.max_tries + 1):
            pose_index = int(gen.choice(len(probs), p=probs))
            rest = tfs[pose_index]
            yaw = _yaw(gen.uniform(-np.pi, np.pi))
            pose0 = yaw @ rest
            cxy, czlo, czhi, com_height, height = _rest_columns(spec, pose_index, rest, cell)
            xy = cxy[:, 0:1] * yaw[:2, 0] + cxy[:, 1:2] * yaw[:2, 1] + pose0[:2, 3]
            zmin = -com_height  # the centre of mass is com_height above the lowest point
            pmin, pmax = xy.min(axis=0) - 0.25 * cell, xy.max(axis=0) + 0.25 * cell
            room_lo, room_hi = lo - pmin, hi - pmax
            if np.any(room_hi < room_lo):
                continue  # footprint too large at this pose / yaw
            f0, bottom, top = _footprint(xy, czlo, czhi, cell)
            for _c in range(candidates):
                # whole-cell shifts keep the item's footprint grid aligned with the top map
                n_lo = np.ceil(room_lo / cell).astype(np.int64)
                n_hi = np.floor(room_hi / cell).astype(np.int64)
                if np.any(n_hi < n_lo):
                    break
                if low_cdf is not None and _c % 2 == 1:
                    # every other candidate aims the footprint's centre at a low spot of the heap
                    cell_ij = np.array(np.unravel_index(np.searchsorted(low_cdf, gen.random() * low_cdf[-1]), top_map.shape))
                    shift_n = np.clip(cell_ij + g0 - f0 - np.array(bottom.shape) // 2, n_lo, n_hi)
                else:
                    shift_n = np.array([gen.integers(n_lo[0], n_hi[0] + 1), gen.integers(n_lo[1], n_hi[1] + 1)])
                o = f0 + shift_n - g0
                window = support[o[0] : o[0] + bottom.shape[0], o[1] : o[1] + bottom.shape[1]]
                lift = max(float(np.max(window - bottom)), 0.0)
                if lift > 0.0:
                    lift += params.clearance_m
                over = lift + height > rim + 1e-9
                if over and (not placed or lift + height > rim + params.overfill_m + 1e-9):
                    worst_height = min(worst_height, lift + height)
                    continue
                z_com = lift - zmin  # p is relative to the centre of mass
                com = pose0[:2, 3] / cell - f0  # centre of mass in footprint cells
                raw = top_map[o[0] : o[0] + bottom.shape[0], o[1] : o[1] + bottom.shape[1]]
                steady = lift == 0.0 or _supported(raw, bottom, lift, com, params)
                feasible += steady and not over
                key = (over, not steady, z_com)
                if best is None or key < best[0]:
                    pose = pose0.copy()
                    pose[:2, 3] += shift_n * cell
                    pose[2, 3] = z_com
                    best = (key, pose, (o, top + lift))
            if feasible > 0:  # a steady spot below the rim among this pose's candidates
                break
            if best is not None and tries >= params.settle_tries:
                break  # a crowded tote: take the best drop found so far
        if best is None:
            if not np.isfinite(worst_height):
                raise InvalidParameterError(
                    f"item {spec.name!r} (dimensions {spec.dimensions_m} m) does not fit inside the "
                    f"{'tote' if tote is not None else 'area'} of {np.round(hi - lo, 3).tolist()} m"
                )
            if not placed:
                raise InvalidParameterError(
                    f"item {spec.name!r} (dimensions {spec.dimensions_m} m) does not fit inside the tote: "
                    f"it would stick out {worst_height - rim:.3f} m above the rim ({rim:.3f} m)"
                )
            raise InvalidParameterError(
                f"the tote is full: item {k + 1} of {len(specs)} ({spec.name!r}) would stick out "
                f"{worst_height - rim:.3f} m above the rim ({rim:.3f} m), more than overfill_m = "
                f"{params.overfill_m} m; use fewer or smaller items"
            )
        _, pose, (o, item_top) = best
        win = top_map[o[0] : o[0] + item_top.shape[0], o[1] : o[1] + item_top.shape[1]]
        np.maximum(win, item_top, out=win)
        mesh = _model(spec).copy()
        mesh.apply_transform(pose)
        mesh.metadata["name"] = spec.name
        placed.append(SceneItem(spec.name, spec, mesh, pose, k + 1))
    placed.sort(key=lambda it: it.label)
    return Scene(placed, tote)
