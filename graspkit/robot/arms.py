"""The robots graspkit can check grasps for, and their work cells.

========  ==================================================  ==================================
name      arm and tool                                        work cell
========  ==================================================  ==================================
baxter    Baxter, left arm Pincher / right arm vacuum,        ``workcell_arc2017.json``
          thesis mounts (W1 roll dead zone)
ur5       UR5, ``wide`` gripper on the flange (free wrist)   ``workcell_arc2017_ur5.json``
========  ==================================================  ==================================

Baxter is the default everywhere.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import InvalidParameterError

if TYPE_CHECKING:
    from .workcell import Workcell

__all__ = ["ROBOTS", "WORKCELL_FILES", "DEFAULT_GRIPPER", "check_robot", "robot_workcell"]

#: Known robot names, the default first.
ROBOTS = ("baxter", "ur5")

#: Bundled work-cell file of each robot (in ``graspkit/data``).
WORKCELL_FILES = {"baxter": "workcell_arc2017.json", "ur5": "workcell_arc2017_ur5.json"}

#: The gripper each single-arm robot carries.
DEFAULT_GRIPPER = {"ur5": "wide"}


def check_robot(robot: str) -> str:
    """Return the robot's registry name (lower case) or raise :class:`InvalidParameterError`.

    Examples
    --------
    >>> check_robot("UR5")
    'ur5'
    """
    if not isinstance(robot, str) or robot.lower() not in ROBOTS:
        raise InvalidParameterError(f"unknown robot {robot!r}; known robots: {', '.join(ROBOTS)}")
    return robot.lower()


def robot_workcell(robot: str = "baxter") -> Workcell:
    """The bundled ARC'17 work cell of ``robot``: the tote and bin poses in its base frame."""
    from importlib import resources

    from .workcell import load_workcell

    name = check_robot(robot)
    with resources.as_file(resources.files("graspkit") / "data" / WORKCELL_FILES[name]) as path:
        return load_workcell(path)
