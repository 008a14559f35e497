"""The planner registry and the :func:`plan_grasps` dispatcher.

Planners register by name with a lazy ``"module:function"`` target, so importing graspkit does
not import any planner.  Planners that live above this layer (the clutter meta-planner in
:mod:`graspkit.strategy`) are registered by :mod:`graspkit` itself, never named here.  A planner is called as
``func(cloud, *, gripper=GripperSpec, up=(3,) unit vector, rng=Generator, **params) -> Grasps``.
A planner that names the robust keywords (``obstacles``, ``imprecision``, ``rank``, ``mass``,
``soft``) in its signature gets them checked (:class:`graspkit.robust.options.RobustOptions`);
any other planner gets only those a caller set to a non-default value, among its ``**params``.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any, Callable

import numpy as np

from ._validate import as_rng, check_up
from .cloud.types import PointsLike, as_cloud
from .errors import InvalidParameterError, UnknownMethodError, warnings_once_per_call
from .grasp import Grasps
from .grippers import GripperSpec, get_gripper

# as_rng and check_up live in graspkit._validate; they are re-exported here for old imports.
__all__ = ["plan_grasps", "register_planner", "get_planner", "planner_names", "available_planners", "as_rng", "check_up",
           "DEFAULT_GRIPPER"]

# name -> "module:function" (lazy) or a callable
_REGISTRY: dict[str, str | Callable[..., Grasps]] = {
    "centroid": "graspkit.baseline:plan_centroid",
    "cna": "graspkit.cna:plan_cna",
    "haf": "graspkit.haf:plan_haf",
    "agile": "graspkit.agile:plan_agile",
}

#: Gripper used when the caller names none, per planner.
DEFAULT_GRIPPER: dict[str, str | tuple[str, ...]] = {"centroid": "vacuum", "cna": "vacuum", "haf": "pincher", "agile": "pincher"}


def register_planner(name: str, target: str | Callable[..., Grasps], *,
                     default_gripper: str | tuple[str, ...] = "pincher") -> None:
    """Register a planner under ``name`` (a callable or a lazy ``"module:function"`` string).

    ``default_gripper`` is a name, or a tuple of names for a planner that takes several (``grippers=``)."""
    if not isinstance(name, str) or not name:
        raise InvalidParameterError("planner name must be a non-empty string")
    _REGISTRY[name.lower()] = target
    DEFAULT_GRIPPER.setdefault(name.lower(), default_gripper)


def get_planner(name: str) -> Callable[..., Grasps]:
    """The planner function registered under ``name`` (case-insensitive), imported on first use.

    Raises
    ------
    UnknownMethodError
        If ``name`` is not registered, or its module cannot be imported in this installation.
    """
    if not isinstance(name, str):
        raise UnknownMethodError(f"method must be a string, got {type(name).__name__}")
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


def planner_names() -> list[str]:
    """Registered planner names, in registration order; nothing is imported."""
    return list(_REGISTRY)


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


#: The default ``up`` (robot or world frame, z up); compared by identity, so that an explicit
#: ``(0, 0, 1)`` is told apart from the default.
_DEFAULT_UP = (0.0, 0.0, 1.0)


def plan_grasps(
    points: PointsLike,
    method: str = "cna",
    gripper: str | GripperSpec | tuple[str | GripperSpec, ...] | list[str | GripperSpec] | None = None,
    *,
    rng: None | int | np.random.Generator = None,
    up: Any = _DEFAULT_UP,
    obstacles: Any = None,
    imprecision: Any = (0.01, 2.0),
    rank: str = "robust",
    mass: float | None = None,
    soft: bool | None = None,
    **params: Any,
) -> Grasps:
    """Plan ranked grasps on a point cloud, ranked by their chance of success under the arm's error.

    Parameters
    ----------
    points : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        The object segment (or a whole scene for clutter-capable planners), metres.
    method : str
        ``"cna"``, ``"haf"``, ``"agile"`` or ``"centroid"`` (a baseline), or a registered name.
    gripper : str, GripperSpec or tuple of them, optional
        ``"vacuum"``, ``"pincher"``, ``"wide"`` (or a custom spec).  Defaults per method.  A tuple or
        list (``("vacuum", "wide")``) is passed as ``grippers=`` to a planner that plans for
        several (clutter mode), with its first entry as ``gripper``.
    rng : None, int or numpy Generator
        Seed for stochastic stages; the same seed gives the same grasps.
    up : (3,) float or "auto"
        Direction against gravity in the cloud's frame; default ``(0, 0, 1)`` (robot or world
        frame, z up).  ``"auto"`` takes it from the cloud's support plane
        (:func:`graspkit.cloud.gravity.estimate_up`) and records it in ``info["up"]``, with
        ``info["up_source"] = "auto"``.  With the default on a cloud that looks camera-framed, a
        :class:`~graspkit.errors.FrameWarning` names the fix.
    obstacles : (M, 3) float, optional
        The observed points that are not the item (tote walls and floor, neighbours), in the
        frame of ``points`` (m).  A grasp whose swept tool (pre-grasp 10 cm back to the grasp,
        fingers or cup and the body up to the wrist) hits them is dropped; ``info["dropped"]``
        counts them by reason.  None: nothing known.
    imprecision : (float, float)
        RMS position (m) and rotation (deg) error of the arm, for ``meta["p_success"]``.
    rank : {"robust", "nominal"}
        ``"robust"`` sorts by ``p_success`` (ties by the planner's score); ``"nominal"`` keeps
        the planner's order and still writes ``p_success``.
    mass : float, optional
        Item mass (kg) for the suction wrench; default estimated from the segment.
    soft : bool, optional
        Soft item: the pinch model (depth and spot).  None: the planner's default (True for CNA
        with a parallel gripper).
    **params
        Planner parameters (see each planner's parameter dataclass).

    Returns
    -------
    Grasps
        Best first, with ``meta["p_success"]`` in [0, 1].  Empty, with ``info["reason"]``, when
        nothing was found (or every grasp hit an obstacle).
    """
    from .robust.options import RobustOptions  # on first use: graspkit's import stays light

    func = get_planner(method)
    choice = gripper if gripper is not None else DEFAULT_GRIPPER.get(method.lower(), "pincher")
    if isinstance(choice, (tuple, list)):
        if not choice:
            raise InvalidParameterError("gripper must name at least one gripper, got an empty sequence")
        names = tuple(get_gripper(g).name if isinstance(g, GripperSpec) else g for g in choice)
        if gripper is not None or "grippers" not in params:  # a default pair never overrides grippers=
            params["grippers"] = names
        choice = choice[0]
    spec = get_gripper(choice)
    cloud_in = points
    opts = RobustOptions(obstacles, imprecision, rank, mass, soft)
    if _takes_robust(func):
        robust = {"obstacles": opts.obstacles, "imprecision": opts.imprecision, "rank": opts.rank, "mass": opts.mass,
                  "soft": opts.soft}
    else:  # a planner without the robust keywords sees only those the caller set
        default = RobustOptions()
        robust = {k: v for k, v in (("obstacles", obstacles), ("imprecision", imprecision), ("rank", rank),
                                    ("mass", mass), ("soft", soft))
                  if (v is not None if k == "obstacles" else getattr(opts, k) != getattr(default, k))}
    from .cloud.gravity import resolve_up

    with warnings_once_per_call():  # each warning category at most once per call
        cloud = as_cloud(cloud_in)
        up_vec, up_info = resolve_up(cloud, up, check_up, is_default=up is _DEFAULT_UP)
        grasps = func(cloud, gripper=spec, up=up_vec, rng=as_rng(rng), **robust, **params)
    grasps.info.update(up_info)
    grasps.info.update(getattr(cloud, "header", None) or {})  # a bag cloud's frame_id and stamp
    return grasps


def _takes_robust(func: Callable[..., Grasps]) -> bool:
    """True when ``func`` names ``obstacles`` as a keyword parameter."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return False
    par = sig.parameters.get("obstacles")
    return par is not None and par.kind in (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
