"""The planner registry and the :func:`plan_grasps` dispatcher.

Planners register by name with a lazy ``"module:function"`` target, so importing graspkit does
not import any planner.  A planner is called as
``func(cloud, *, gripper=GripperSpec, up=(3,) unit vector, rng=Generator, **params) -> Grasps``.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable

import numpy as np

from .cloud.types import PointsLike, as_cloud
from .errors import InvalidParameterError, UnknownMethodError, warnings_once_per_call
from .grasp import Grasps
from .grippers import GripperSpec, get_gripper

__all__ = ["plan_grasps", "register_planner", "available_planners", "as_rng", "check_up", "DEFAULT_GRIPPER"]

# name -> "module:function" (lazy) or a callable
_REGISTRY: dict[str, str | Callable[..., Grasps]] = {
    "centroid": "graspkit.baseline:plan_centroid",
    "cna": "graspkit.cna:plan_cna",
    "haf": "graspkit.haf:plan_haf",
    "agile": "graspkit.agile:plan_agile",
    "clutter": "graspkit.strategy.clutter:plan_clutter",
}

#: Gripper used when the caller names none, per planner.
DEFAULT_GRIPPER = {"centroid": "vacuum", "cna": "vacuum", "haf": "pincher", "agile": "pincher"}


def register_planner(name: str, target: str | Callable[..., Grasps], *, default_gripper: str = "pincher") -> None:
    """Register a planner under ``name`` (a callable or a lazy ``"module:function"`` string)."""
    if not isinstance(name, str) or not name:
        raise InvalidParameterError("planner name must be a non-empty string")
    _REGISTRY[name.lower()] = target
    DEFAULT_GRIPPER.setdefault(name.lower(), default_gripper)


def _resolve(name: str) -> Callable[..., Grasps]:
    key = name.lower()
    if key not in _REGISTRY:
        raise UnknownMethodError(f"unknown planning method {name!r}; known: {sorted(_REGISTRY)}")
    target = _REGISTRY[key]
    if callable(target):
        return target
    module_name, func_name = target.split(":")
    try:
        module = importlib.import_module(module_name)
        func = getattr(module, func_name)
    except (ImportError, AttributeError) as exc:
        raise UnknownMethodError(
            f"planning method {name!r} is not available in this build of graspkit ({exc}); "
            f"available: {available_planners()}"
        ) from None
    _REGISTRY[key] = func
    return func


def available_planners() -> list[str]:
    """Names of the planners that can be imported in this installation."""
    names = []
    for key, target in _REGISTRY.items():
        if callable(target):
            names.append(key)
            continue
        module_name, func_name = target.split(":")
        try:
            if hasattr(importlib.import_module(module_name), func_name):
                names.append(key)
        except ImportError:
            continue
    return names


def as_rng(rng: None | int | np.random.Generator) -> np.random.Generator:
    """Turn ``None``, a seed or a Generator into a Generator (no global random state)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer)):
        return np.random.default_rng(rng)
    raise InvalidParameterError(f"rng must be None, an int seed or a numpy Generator, got {type(rng).__name__}")


def check_up(up: Any) -> np.ndarray:
    """Validate the ``up`` vector (against gravity) and return it as a unit ``(3,)`` array."""
    u = np.asarray(up, dtype=np.float64).reshape(-1)
    if u.shape != (3,) or not np.isfinite(u).all() or np.linalg.norm(u) < 1e-9:
        raise InvalidParameterError(f"up must be a finite non-zero 3-vector, got {up!r}")
    return u / np.linalg.norm(u)


#: The default ``up`` (robot or world frame, z up); compared by identity, so that an explicit
#: ``(0, 0, 1)`` is told apart from the default.
_DEFAULT_UP = (0.0, 0.0, 1.0)


def plan_grasps(
    points: PointsLike,
    method: str = "cna",
    gripper: str | GripperSpec | None = None,
    *,
    rng: None | int | np.random.Generator = None,
    up: Any = _DEFAULT_UP,
    **params: Any,
) -> Grasps:
    """Plan ranked grasps on a point cloud.

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        The object segment (or a whole scene for clutter-capable planners), metres.
    method : str
        ``"cna"``, ``"haf"``, ``"agile"`` or ``"centroid"`` (a baseline), or a registered name.
    gripper : str or GripperSpec, optional
        ``"vacuum"`` or ``"pincher"`` (or a custom spec).  Defaults per method.
    rng : None, int or numpy Generator
        Seed for stochastic stages; the same seed gives the same grasps.
    up : (3,) float or "auto"
        Direction against gravity in the cloud's frame; default ``(0, 0, 1)`` (robot or world
        frame, z up).  ``"auto"`` takes it from the cloud's support plane
        (:func:`graspkit.cloud.gravity.estimate_up`) and records it in ``info["up"]``, with
        ``info["up_source"] = "auto"``.  With the default on a cloud that looks camera-framed, a
        :class:`~graspkit.errors.FrameWarning` names the fix.
    **params
        Planner parameters (see each planner's parameter dataclass).

    Returns
    -------
    Grasps
        Best first.  Empty, with ``info["reason"]``, when nothing was found.
    """
    if not isinstance(method, str):
        raise UnknownMethodError(f"method must be a string, got {type(method).__name__}")
    func = _resolve(method)
    spec = get_gripper(gripper if gripper is not None else DEFAULT_GRIPPER.get(method.lower(), "pincher"))
    from .cloud.gravity import resolve_up

    with warnings_once_per_call():  # each warning category at most once per call
        cloud = as_cloud(points)
        up_vec, up_info = resolve_up(cloud, up, check_up, is_default=up is _DEFAULT_UP)
        grasps = func(cloud, gripper=spec, up=up_vec, rng=as_rng(rng), **params)
    grasps.info.update(up_info)
    return grasps
