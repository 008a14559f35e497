"""Shared argument validators: random generators, the ``up`` vector, numeric ranges and the
keyword router that maps flat planner keywords to their stage dataclasses.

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

__all__ = ["as_rng", "check_up", "check_positive", "check_int", "check_in_range", "is_real", "route_params"]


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
