"""Gripper specifications.

Two grippers from the thesis: the two-finger "Pincher" (Table 3.1) on Baxter's left arm and the
vacuum cup (Table 3.2) on the right arm.  A generic wide parallel gripper and agile_grasp's
default hand are provided for comparison.  All lengths are metres.

References
----------
Thesis section 3.2.1, Tables 3.1 and 3.2.

The tool body
-------------
So that the whole tool can collide (:mod:`graspkit.collision`), a spec also carries the body behind
the fingers or the cup, in the tool frame (z = approach, x = closing, origin at the tool centre
point; negative z is behind the contact):

* the fingers (parallel): two boxes, ``finger_thickness`` along x outside the opening,
  ``finger_depth`` along y, from the tips (z = 0) back to ``z = -finger_length``;
* the cup (suction): a cylinder of ``cup_outer_diameter`` from the lip (z = 0) back to
  ``z = -cup_length``;
* the palm: a box ``palm_width`` along x by ``palm_depth`` along y by ``palm_length`` along the
  approach, right behind the finger bases (or the cup);
* the wrist: a cylinder of ``wrist_radius`` on the tool axis, ``wrist_length`` long, right behind
  the palm: the tool's shaft and the robot's wrist up to where nothing more is modelled.

A zero size means "no such part".  A custom gripper is a spec written by the user, e.g. a 10 cm
gripper with 5 cm fingers on a 6 cm wide housing and a 3.5 cm wrist::

    GripperSpec(name="mine", kind="parallel", max_opening=0.10, finger_length=0.05,
                finger_depth=0.02, finger_thickness=0.01, tool_length=0.12,
                palm_width=0.13, palm_depth=0.06, palm_length=0.07,
                wrist_radius=0.035, wrist_length=0.25)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .errors import InvalidParameterError, UnknownGripperError

_BODY_FIELDS = ("cup_length", "palm_width", "palm_depth", "palm_length", "wrist_radius", "wrist_length")

__all__ = ["GripperSpec", "PINCHER", "VACUUM", "WIDE_PARALLEL", "AGILE_HAND", "get_gripper", "GRIPPERS"]


@dataclass(frozen=True)
class GripperSpec:
    """Geometry of one gripper, in metres.

    Parameters
    ----------
    name : str
        Registry name (``"pincher"``, ``"vacuum"``, ...).
    kind : {"parallel", "suction"}
        Two-finger parallel jaw or suction cup.
    max_opening, min_opening : float
        Inside opening between the fingers (parallel only).
    finger_length : float
        Length of each finger along the approach (tool z).
    finger_depth : float
        Finger extent along tool y (perpendicular to closing and approach).
    finger_thickness : float
        Finger extent along the closing direction (tool x).
    cup_outer_diameter, cup_inner_diameter : float
        Suction lip outer diameter and the diameter of its hole (suction only).
    tool_length : float
        Distance from the wrist mount to the tool centre point.
    symmetry_deg : float
        Roll about the approach under which the gripper looks the same: 180 for a two-finger
        gripper, 0 for "any roll" (a round cup).
    cup_length : float
        Height of the cup along the approach, from the lip back to where the body starts (m;
        suction only).
    palm_width, palm_depth, palm_length : float
        The palm box behind the finger bases (or the cup): along the closing x, along y, along
        the approach (m).  0 = no palm.
    wrist_radius, wrist_length : float
        The cylinder on the tool axis behind the palm (m).  0 = no wrist.
    """

    name: str
    kind: str
    max_opening: float = 0.0
    min_opening: float = 0.0
    finger_length: float = 0.0
    finger_depth: float = 0.0
    finger_thickness: float = 0.0
    cup_outer_diameter: float = 0.0
    cup_inner_diameter: float = 0.0
    tool_length: float = 0.0
    symmetry_deg: float = 180.0
    cup_length: float = 0.0
    palm_width: float = 0.0
    palm_depth: float = 0.0
    palm_length: float = 0.0
    wrist_radius: float = 0.0
    wrist_length: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("parallel", "suction"):
            raise InvalidParameterError(f"GripperSpec.kind must be 'parallel' or 'suction', got {self.kind!r}")
        for fname in ("max_opening", "min_opening", "finger_length", "finger_depth", "finger_thickness",
                      "cup_outer_diameter", "cup_inner_diameter", "tool_length"):
            if getattr(self, fname) < 0:
                raise InvalidParameterError(f"GripperSpec.{fname} must be >= 0 m, got {getattr(self, fname)}")
        for fname in _BODY_FIELDS:
            v = getattr(self, fname)
            if not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v) or v < 0:
                raise InvalidParameterError(f"GripperSpec.{fname} must be a finite length >= 0 m, got {v!r}")
            object.__setattr__(self, fname, float(v))
        if (self.palm_length > 0) != (self.palm_width > 0 and self.palm_depth > 0):
            raise InvalidParameterError(
                "GripperSpec palm needs all of palm_width, palm_depth, palm_length > 0 m (or palm_length = 0 for "
                f"no palm), got {self.palm_width}, {self.palm_depth}, {self.palm_length}")
        if (self.wrist_length > 0) != (self.wrist_radius > 0):
            raise InvalidParameterError(
                "GripperSpec wrist needs both wrist_radius and wrist_length > 0 m (or both 0 for no wrist), "
                f"got {self.wrist_radius}, {self.wrist_length}")
        if self.kind == "parallel" and not self.max_opening > self.min_opening:
            raise InvalidParameterError(
                f"max_opening ({self.max_opening} m) must exceed min_opening ({self.min_opening} m)"
            )
        if self.kind == "suction" and not self.cup_outer_diameter > self.cup_inner_diameter:
            raise InvalidParameterError("cup_outer_diameter must exceed cup_inner_diameter")

    @property
    def is_suction(self) -> bool:
        return self.kind == "suction"

    @property
    def cup_radius(self) -> float:
        """Outer radius of the suction lip (m)."""
        return self.cup_outer_diameter / 2

    @property
    def outer_width(self) -> float:
        """Outer width of the open hand across both fingers (m)."""
        return self.max_opening + 2 * self.finger_thickness

    @property
    def head_length(self) -> float:
        """Length of the fingers (parallel) or the cup (suction) along the approach (m)."""
        return self.cup_length if self.is_suction else self.finger_length

    @property
    def body_length(self) -> float:
        """Length of the whole modelled tool, tips (or lip) to the back of the wrist (m)."""
        return self.head_length + self.palm_length + self.wrist_length

    def with_(self, **changes: float | str) -> "GripperSpec":
        """A copy with some fields changed (a custom gripper)."""
        return replace(self, **changes)


#: The thesis's two-finger gripper (Table 3.1): 35 cm fingers, 0-3.5 cm opening.  The fingers reach
#: the whole 35 cm to the wrist mount (``tool_length``), so the body behind them is Baxter's: the
#: electric parallel gripper's housing as the palm (9 x 5 x 5 cm, an assumption from its published
#: outline, not measured) and the wrist link as the wrist (4.5 cm radius, 15 cm long, an assumption).
PINCHER = GripperSpec(
    name="pincher", kind="parallel", max_opening=0.035, min_opening=0.0, finger_length=0.35,
    finger_depth=0.025, finger_thickness=0.01, tool_length=0.35, symmetry_deg=180.0,
    palm_width=0.09, palm_depth=0.05, palm_length=0.05, wrist_radius=0.045, wrist_length=0.15,
)

#: The thesis's vacuum tool (Table 3.2): 30 cm long, 3.5 cm cup, 2 cm hole.  The cup is 2 cm tall
#: (an assumption: a 3.5 cm bellows cup and its fitting); the rest of the 30 cm, 28 cm, is the tool's
#: shaft up to the wrist mount, modelled as the wrist cylinder, 1.5 cm in radius (an assumption: a
#: shaft narrower than the cup).  No palm.
VACUUM = GripperSpec(
    name="vacuum", kind="suction", cup_outer_diameter=0.035, cup_inner_diameter=0.02,
    tool_length=0.30, symmetry_deg=0.0, cup_length=0.02, wrist_radius=0.015, wrist_length=0.28,
)

#: A generic wider parallel gripper (8.5 cm opening), e.g. for HAF training comparisons: a palm of
#: 11 cm along the closing x by 6 cm by 8 cm along the approach right behind the finger bases, then a
#: wrist cylinder of 4 cm radius reaching 30 cm further back.
WIDE_PARALLEL = GripperSpec(
    name="wide", kind="parallel", max_opening=0.085, min_opening=0.0, finger_length=0.06,
    finger_depth=0.02, finger_thickness=0.01, tool_length=0.15, symmetry_deg=180.0,
    palm_width=0.11, palm_depth=0.06, palm_length=0.08, wrist_radius=0.04, wrist_length=0.30,
)

#: agile_grasp's default hand: 9 cm outer diameter, 1 cm fingers, 6 cm deep, +-2 cm high.  Its palm is
#: the 9 cm bar joining the fingers, 4 cm along y and 2 cm along the approach (an assumption: agile_grasp
#: models the fingers only); no wrist.
AGILE_HAND = GripperSpec(
    name="agile", kind="parallel", max_opening=0.07, min_opening=0.0, finger_length=0.06,
    finger_depth=0.04, finger_thickness=0.01, tool_length=0.06, symmetry_deg=180.0,
    palm_width=0.09, palm_depth=0.04, palm_length=0.02,
)

GRIPPERS: dict[str, GripperSpec] = {g.name: g for g in (PINCHER, VACUUM, WIDE_PARALLEL, AGILE_HAND)}
_ALIASES = {"suction": "vacuum", "two_finger": "pincher", "parallel": "pincher"}


def get_gripper(gripper: str | GripperSpec) -> GripperSpec:
    """Return a :class:`GripperSpec` for a spec or a registered name (case-insensitive)."""
    if isinstance(gripper, GripperSpec):
        return gripper
    if not isinstance(gripper, str):
        raise UnknownGripperError(f"gripper must be a name or a GripperSpec, got {type(gripper).__name__}")
    key = _ALIASES.get(gripper.lower(), gripper.lower())
    if key not in GRIPPERS:
        raise UnknownGripperError(f"unknown gripper {gripper!r}; known: {sorted(GRIPPERS)}")
    return GRIPPERS[key]
