"""Robot imprecision in the simulated trials: a random error of the executed tool pose.

References
----------
Thesis section 5.3 ("the robot has 1cm accuracy").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from .._validate import as_rng
from ..transforms import matrix_from_axis_angle

__all__ = ["ImprecisionParams", "perturb_poses"]

_MEAN_NORM_3D = float(np.sqrt(8.0 / np.pi))  # E|e| / sigma for an isotropic 3-D Gaussian


@dataclass(frozen=True)
class ImprecisionParams:
    """Robot imprecision: an isotropic random error of the executed tool pose.

    Parameters
    ----------
    position_error_m : float
        Mean length of the 3-D position error (m).  The thesis reports about 1 cm accuracy for
        Baxter (section 5.3), hence 0.01.  The per-axis sigma is this divided by sqrt(8/pi)
        (6.3 mm for 1 cm).
    angle_error_deg : float
        Mean rotation error (deg): 1 deg, the order of a camera-to-robot calibration error.

    References
    ----------
    Thesis section 5.3 ("the robot has 1cm accuracy").
    """

    position_error_m: float = 0.01
    angle_error_deg: float = 1.0

    def __post_init__(self) -> None:
        for name in ("position_error_m", "angle_error_deg"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidParameterError(f"ImprecisionParams.{name} must be finite and >= 0, got {v}")

    @property
    def position_sigma(self) -> float:
        """Per-axis standard deviation of the position error (m)."""
        return self.position_error_m / _MEAN_NORM_3D

    @property
    def angle_sigma(self) -> float:
        """Per-axis standard deviation of the rotation vector (rad)."""
        return np.radians(self.angle_error_deg) / _MEAN_NORM_3D

    @property
    def enabled(self) -> bool:
        return self.position_error_m > 0 or self.angle_error_deg > 0


def perturb_poses(poses: np.ndarray, params: ImprecisionParams | None = None, rng: Any = None) -> np.ndarray:
    """Executed poses: the nominal ones with a random position and orientation error.

    Parameters
    ----------
    poses : (M, 4, 4) or (4, 4) float
        Nominal tool poses (world).
    params : ImprecisionParams, optional
    rng : None, int or Generator

    Returns
    -------
    (M, 4, 4) or (4, 4) float
        Rotation error applied in the world frame about the tool centre point.
    """
    params = params or ImprecisionParams()
    g = as_rng(rng)
    arr = np.asarray(poses, dtype=np.float64)
    single = arr.ndim == 2
    arr = arr.reshape(-1, 4, 4).copy()
    m = len(arr)
    dp = g.normal(scale=params.position_sigma, size=(m, 3))
    rv = g.normal(scale=params.angle_sigma, size=(m, 3))
    ang = np.linalg.norm(rv, axis=1)
    axis = np.where(ang[:, None] > 1e-15, rv / np.maximum(ang, 1e-300)[:, None], [0.0, 0.0, 1.0])
    Rm = matrix_from_axis_angle(axis, ang)
    arr[:, :3, :3] = Rm @ arr[:, :3, :3]
    arr[:, :3, 3] += dp
    return arr[0] if single else arr
