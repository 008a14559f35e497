"""Constants of the grasp outcome model (cup, fingers, friction, forces), one frozen dataclass.

Shared by the vacuum model (:mod:`.suction`), the finger model (:mod:`.pincher`) and the
dispatcher (:mod:`.outcome`), so that none of them imports another for it.

References
----------
Thesis sections 3.2.1 (Tables 3.1, 3.2) and 5.3; docs/evaluation.md.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["OutcomeParams"]


@dataclass(frozen=True)
class OutcomeParams:
    """Constants of the outcome model (SI units; see docs/evaluation.md for each source).

    Parameters
    ----------
    gravity : float
        m/s^2.
    lift_accel : float
        Peak upward acceleration of the 10 cm lift (m/s^2): 0.4 = a 10 cm move in 1 s, triangular profile.
    approach_distance : float
        Pre-grasp stand-off along the approach (m), the robot issue's 10 cm.
    contact_tol : float
        Penetration tolerated at the end of an approach before it counts as a collision (m).
    vacuum_pressure_pa : float
        Pressure difference under a sealed cup (Pa); 50 kPa gives ~30 N over the full 3.5 cm lip.
    planarity_tol : float
        How far a surface point may lie off the seal plane and still touch the lip (m).
    max_tilt_deg : float
        Largest angle between the surface normal and the cup axis the lip follows (deg).
    min_lip_width : float
        Narrowest band of lip contact, outwards from the hole, that still seals (m).
    vacuum_reach : float
        Overtravel beyond the pose at which the cup still meets the surface (m): the guarded move.
    cup_friction : float
        Friction coefficient of the rubber lip on packaging.
    soft_vacuum_hold_n : float
        Largest weight a sealed cup carries on a deformable package (N): the film sags and peels.
    cup_directions, cup_radial_cells : int
        Lip sampling: directions around the hole and radial cells across the lip.
    grip_force_n : float
        Squeeze of the fingers at the fingertips (N).
    finger_friction : float
        Friction coefficient of the plastic fingers on packaging.
    pad_compliance : float
        Depth within which finger cells count as one contact patch (m).
    finger_grid : (int, int)
        Fingertip cross-section rays (across the thickness, across the depth).
    close_grid : (int, int)
        Inner-face closing rays (across the depth, along the finger).
    close_depth_max : float
        How far behind the tips the closing rays reach (m).
    soft_reach : float
        Deformable items: the fingertips must come within this distance of the material (m).
    flimsy_depth : float
        Flimsy items: the fingertips must reach this far into the material (m).
    soft_hold_n : float
        Largest weight a pinched fold of soft material carries (N).
    label_radius : float
        Radius of the label patch of items flagged ``has_label`` (m).
    """

    gravity: float = 9.81
    lift_accel: float = 0.4
    approach_distance: float = 0.10
    contact_tol: float = 0.002
    vacuum_pressure_pa: float = 50e3
    planarity_tol: float = 0.003
    max_tilt_deg: float = 25.0
    min_lip_width: float = 0.0025
    vacuum_reach: float = 0.02
    cup_friction: float = 0.5
    soft_vacuum_hold_n: float = 6.0
    cup_directions: int = 24
    cup_radial_cells: int = 6
    grip_force_n: float = 20.0
    finger_friction: float = 0.4
    pad_compliance: float = 0.0015
    finger_grid: tuple[int, int] = (3, 6)
    close_grid: tuple[int, int] = (5, 12)
    close_depth_max: float = 0.15
    soft_reach: float = 0.005
    flimsy_depth: float = 0.0
    soft_hold_n: float = 2.5
    label_radius: float = 0.03

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            for x in vals:
                if not np.isfinite(x) or (x < 0 and f.name != "flimsy_depth"):
                    raise InvalidParameterError(f"OutcomeParams.{f.name} must be finite and >= 0, got {v!r}")
        if not 0 < self.max_tilt_deg < 90:
            raise InvalidParameterError(f"OutcomeParams.max_tilt_deg must be in (0, 90) deg, got {self.max_tilt_deg}")
        if self.cup_directions < 6 or self.cup_radial_cells < 2:
            raise InvalidParameterError("OutcomeParams needs cup_directions >= 6 and cup_radial_cells >= 2")
        if min(self.finger_grid) < 2 or min(self.close_grid) < 2:
            raise InvalidParameterError("OutcomeParams.finger_grid and close_grid need >= 2 rays per axis")
