"""Look up planners in the registry of :mod:`graspkit.planners` without importing any of them.

The one place above the registry that reads it by name: the trials (:mod:`graspkit.evaluate`)
resolve a planner once per run, and the command line lists the registered names in ``--help``.
"""

from __future__ import annotations

from typing import Callable

from . import planners
from .grasp import Grasps

__all__ = ["get_planner", "planner_names"]


def get_planner(name: str) -> Callable[..., Grasps]:
    """The planner function registered as ``name`` (imported on first use).

    Raises
    ------
    UnknownMethodError
        If no planner is registered under ``name`` or it cannot be imported.
    """
    return planners._resolve(name)


def planner_names() -> list[str]:
    """Registered planner names, in registration order; nothing is imported."""
    return list(planners._REGISTRY)
