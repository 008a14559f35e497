"""graspkit: robot grasps from 3D point clouds for warehouse picking.

>>> import graspkit
>>> cloud = graspkit.read_cloud("object.pcd")                        # doctest: +SKIP
>>> grasps = graspkit.plan_grasps(cloud, method="cna", gripper="vacuum")  # doctest: +SKIP
>>> grasps[0].pose   # 4x4 tool2cloud: z = approach, x = closing      # doctest: +SKIP

Only light modules are imported here; I/O, planners and the robot load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import errors
from .cloud.types import Cloud, as_points
from .grasp import Grasp, Grasps
from .grippers import PINCHER, VACUUM, GripperSpec, get_gripper
from .planners import available_planners, get_planner, plan_grasps, register_planner

__version__ = "0.1.0"

__all__ = [
    "Cloud",
    "Grasp",
    "Grasps",
    "GripperSpec",
    "PINCHER",
    "VACUUM",
    "as_points",
    "available_planners",
    "cloud_from_depth",
    "errors",
    "get_gripper",
    "get_planner",
    "plan_grasps",
    "read_cloud",
    "register_planner",
    "write_cloud",
]

# The clutter meta-planner lives above the registry (in graspkit.strategy), so the registry never
# names it; the package face registers it, lazily, so plan_grasps(..., "clutter") always works.
register_planner("clutter", "graspkit.strategy.clutter:plan_clutter", default_gripper=("vacuum", "pincher"))

_LAZY = {
    "read_cloud": "graspkit.cloud.io",
    "write_cloud": "graspkit.cloud.io",
    "cloud_from_depth": "graspkit.cloud.io",
}


def __getattr__(name: str) -> Any:
    if name == "data":  # the bundled-data package (graspkit.data.sample), loaded on first use
        return importlib.import_module(".data", __name__)
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'graspkit' has no attribute {name!r}")
