"""Shared argument validators: random generators, the ``up`` vector, numeric ranges and the
keyword router that maps flat planner keywords to their stage dataclasses, and the
minimum-support rule every planner applies at its entry (:func:`support_reason`).

This module sits just above :mod:`graspkit.errors` so that every layer (cloud kernels, planners,
scene, robot) validates its arguments the same way and with the same messages.  Every check raises
:class:`~graspkit.errors.InvalidParameterError` naming the bad value and the valid range.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any, Iterable, Mapping

import numpy as np

from .errors import InvalidParameterError

__all__ = ["as_rng", "check_up", "check_positive", "check_int", "check_in_range", "is_real", "route_params",
           "support_reason", "SUPPORT_RESOLUTION"]

#: Grid (m) on which :func:`support_reason` counts distinct points by default: 0.1 mm.
SUPPORT_RESOLUTION = 1e-4

# support_reason looks at a strided subset of at most this many rows first (a large cloud passes there)
_SUPPORT_SUBSET = 1024


def is_real(value: Any) -> bool:
    """True for a real number (Python or NumPy int/float), False for bools and everything else."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def as_rng(rng: None | int | np.random.Generator) -> np.random.Generator:
    """Turn ``None``, a seed or a Generator into a Generator (no global random state).

    Parameters
    ----------
    rng : None, int >= 0 or numpy Generator
        ``None`` draws fresh OS entropy; an int is a seed; a Generator is returned unchanged.

    Raises
    ------
    InvalidParameterError
        For a bool, a negative int or anything that is not an integer seed or a Generator.
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        return np.random.default_rng()
    if isinstance(rng, (bool, np.bool_)) or not isinstance(rng, (int, np.integer)):
        raise InvalidParameterError(
            f"rng must be None, an int seed >= 0 or a numpy Generator, got {rng!r} ({type(rng).__name__})"
        )
    if rng < 0:
        raise InvalidParameterError(f"rng seed must be an integer >= 0, got {rng!r}")
    return np.random.default_rng(int(rng))


def check_up(up: Any) -> np.ndarray:
    """Validate the ``up`` vector (against gravity) and return it as a unit ``(3,)`` float64 array."""
    try:
        u = np.asarray(up, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"up must be a finite non-zero 3-vector, got {up!r}") from None
    if u.shape != (3,) or not np.isfinite(u).all() or np.linalg.norm(u) < 1e-9:
        raise InvalidParameterError(f"up must be a finite non-zero 3-vector, got {up!r}")
    return u / np.linalg.norm(u)


def check_positive(name: str, value: Any, unit: str = "", *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float if it is a finite real number > 0 (>= 0 with ``allow_zero``).

    Parameters
    ----------
    name : str
        Parameter name used in the message (e.g. ``"CNAParams.leaf_size"``).
    value : float
        The value to check.  Bools and non-numbers are rejected.
    unit : str
        Unit named in the message (``"m"``, ``"rad"``), optional.
    allow_zero : bool
        Accept 0.
    """
    ok = is_real(value) and math.isfinite(float(value))
    ok = ok and (float(value) >= 0 if allow_zero else float(value) > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        unit = f" {unit}" if unit else ""
        raise InvalidParameterError(f"{name} must be finite and {bound}{unit}, got {value!r}")
    return float(value)


def check_int(name: str, value: Any, lo: int) -> int:
    """Return ``value`` as an int if it is an integer (not a bool) >= ``lo``, else raise."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < lo:
        raise InvalidParameterError(f"{name} must be an integer >= {lo}, got {value!r}")
    return int(value)


def check_in_range(name: str, value: Any, lo: float, hi: float, unit: str = "") -> float:
    """Return ``value`` as a float if it is a real number in the closed range ``[lo, hi]``."""
    if not is_real(value) or not (lo <= float(value) <= hi):
        raise InvalidParameterError(f"{name} must be in [{lo}, {hi}]{unit}, got {value!r}")
    return float(value)


def route_params(
    kwargs: Mapping[str, Any],
    stages: Mapping[str, type],
    *,
    owner: str,
    base: Mapping[str, Any] | None = None,
    owners: Mapping[str, str] | None = None,
    extra: Iterable[str] = (),
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Route flat planner keywords to their frozen stage dataclasses (the one keyword router).

    Each keyword is one of: a stage name with a ready stage instance (``frames=FrameParams()``),
    a field of exactly one stage (``radius=0.02``), a field of several stages that ``owners``
    assigns to one of them, or a name in ``extra`` (passed through).  Flat fields are applied
    on top of a given stage instance (``frames=FrameParams(), radius=0.05`` gives radius 0.05),
    else on top of ``base[stage]``, else on the stage's defaults.

    Parameters
    ----------
    kwargs : mapping
        The caller's keywords.
    stages : mapping of str to dataclass type
        Stage name -> its parameter class, in output order.
    owner : str
        Planner name for messages (``"CNA"``, ``"HAF"``, ``"AGILE"``).
    base : mapping, optional
        Stage name -> current instance to start from (defaults: ``cls()``).
    owners : mapping, optional
        Field name -> stage name for fields that several stages share.
    extra : iterable of str
        Other names the caller accepts; returned in ``rest``.

    Returns
    -------
    stages : dict
        Stage name -> instance, every stage present.
    rest : dict
        The ``extra`` keywords that were given.

    Raises
    ------
    InvalidParameterError
        For an unknown name, a field several stages share with no owner, a stage given an
        object of the wrong class, or a value its stage rejects; the message names the valid ones.
    """
    owners = dict(owners or {})
    extra = set(extra)
    homes: dict[str, list[str]] = {}
    for stage, cls in stages.items():
        for f in fields(cls):
            homes.setdefault(f.name, []).append(stage)
    given: dict[str, Any] = {}
    flat: dict[str, dict[str, Any]] = {}
    rest: dict[str, Any] = {}
    for key, value in kwargs.items():
        if key in stages:
            if not isinstance(value, stages[key]):
                raise InvalidParameterError(
                    f"{owner} parameter {key}= must be a {stages[key].__name__}, got {type(value).__name__}")
            given[key] = value
        elif key in extra:
            rest[key] = value
        elif key in homes:
            if len(homes[key]) > 1 and key not in owners:
                raise InvalidParameterError(
                    f"{owner} parameter {key!r} is ambiguous (a field of {', '.join(homes[key])}); "
                    f"pass it inside a stage object, e.g. {homes[key][0]}=...")
            flat.setdefault(owners.get(key, homes[key][0]), {})[key] = value
        else:
            valid = sorted({*stages, *homes, *extra})
            raise InvalidParameterError(f"unknown {owner} parameter {key!r}; valid: {', '.join(valid)}")
    out: dict[str, Any] = {}
    for stage, cls in stages.items():
        changes = flat.get(stage, {})
        start = given.get(stage, None if base is None else base.get(stage))
        try:
            if start is None:
                out[stage] = cls(**changes)
            else:
                out[stage] = replace(start, **changes) if changes else start
        except TypeError as exc:
            raise InvalidParameterError(f"bad {owner} parameter for {stage}: {exc}") from None
    return out, rest


def _support(pts: np.ndarray, resolution: float) -> tuple[int, float]:
    """Distinct cells of a ``resolution`` grid anchored at the origin (as ``voxel_grid``) and the extent."""
    pts = pts[np.isfinite(pts).all(axis=1)]
    if not len(pts):
        return 0, 0.0
    q = np.floor(pts / resolution)
    q = q[np.lexsort(q.T)]
    distinct = 1 + int(np.count_nonzero((q[1:] != q[:-1]).any(axis=1)))
    return distinct, float((pts.max(axis=0) - pts.min(axis=0)).max())


def support_reason(
    points: np.ndarray,
    *,
    min_points: int,
    min_extent: float = 0.0,
    resolution: float = SUPPORT_RESOLUTION,
    planner: str = "the planner",
) -> str | None:
    """Why a cloud is too small to support a grasp, or None when it is large enough.

    The minimum-support rule that every planner applies at its entry: a cloud with fewer than
    ``min_points`` distinct points, or narrower than ``min_extent``, gives an empty ``Grasps``
    whose ``info["reason"]`` is the string returned here (too few points is a result, not an
    error; points that are not a cloud at all raise in :func:`graspkit.cloud.types.as_points`).

    Parameters
    ----------
    points : (N, 3) float
        The cloud (m), already validated; non-finite rows are ignored.
    min_points : int
        Fewest distinct points (>= 1): points in different cells of a ``resolution`` grid anchored
        at the origin (``floor(p / resolution)``, the voxel of
        :func:`graspkit.cloud.filters.voxel_grid`), so repeated rows count once.
    min_extent : float
        Smallest allowed extent (m, >= 0): the longest side of the points' axis-aligned
        bounding box.
    resolution : float
        Grid edge (m, > 0) for the distinct count; default :data:`SUPPORT_RESOLUTION` (0.1 mm).
        A planner that voxel-filters first passes its voxel edge, so the count is the number of
        points it will keep.
    planner : str
        Name used in the message (``"AGILE"``).

    Returns
    -------
    str or None
        A message naming the count (or extent) and the minimum, or None.

    Raises
    ------
    InvalidParameterError
        For a ``min_points``, ``min_extent`` or ``resolution`` out of range.

    Notes
    -----
    Cost: a strided subset of at most 1024 rows is looked at first; a cloud that passes on the
    subset passes (both the count and the extent only grow with more rows), so the cost does not
    grow with the cloud, and only a cloud that fails on its subset is looked at in full
    (``O(N log N)``).
    """
    need = check_int("min_points", min_points, 1)
    span = check_positive("min_extent", min_extent, "m", allow_zero=True)
    res = check_positive("resolution", resolution, "m")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    step = max(1, -(-len(pts) // _SUPPORT_SUBSET))
    n, extent = _support(pts[::step], res)
    if (n < need or extent < span) and step > 1:
        n, extent = _support(pts, res)
    if n < need:
        return f"{planner} needs at least {need} distinct points (on a {res * 1e3:g} mm grid), got {n}"
    if extent < span:
        return f"{planner} needs a cloud at least {span * 1e3:g} mm across, got {extent * 1e3:.3g} mm"
    return None
