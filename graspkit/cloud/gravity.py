"""Gravity from the cloud: the up vector of the dominant support plane.

Most clouds either come in a robot or world frame with ``z`` up, or straight from a camera
(``z`` forward, ``y`` down).  A camera-framed cloud planned with ``up = (0, 0, 1)`` gives tilted
grasps.  :func:`support_plane` finds the plane the scene rests on: one of the largest planes
(:func:`graspkit.cloud.sac.extract_models`, PROSAC) with (nearly) every other point on one side
of it.  Its normal, turned toward the points that rest on it (or toward the sensor when nothing
rests on it), is the up vector.  The frame warning of :func:`resolve_up` is stricter: objects
must rest on the plane and the sensor must look at it from at least 20 cm away.

>>> import graspkit
>>> from graspkit.cloud.gravity import estimate_up
>>> up = estimate_up(graspkit.read_cloud(graspkit.data.sample("test0")))  # doctest: +SKIP
>>> grasps = graspkit.plan_grasps(cloud, "cna", up="auto")                 # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import EmptyCloudError, FrameWarning, warn_once
from .types import Cloud, PointsLike, as_cloud

__all__ = ["SupportPlane", "support_plane", "estimate_up", "resolve_up", "TILT_WARN_DEG"]

#: A support plane tilted more than this from the default up (degrees) makes the default suspect.
TILT_WARN_DEG = 30.0

_MAX_POINTS = 2000      # points the plane search looks at (a fixed, evenly spread subset)
_MAX_ITERATIONS = 100   # PROSAC hypotheses per plane (a dominant plane is found in a few)
_THRESHOLD = 0.01       # plane inlier threshold, m
_MIN_FRACTION = 0.2     # smallest share of the points the support plane must hold
_SIDE_TOL = 0.01        # how far below the plane other points may lie, m
_SIDE_FRACTION = 0.95   # share of the other points that must lie on the plane's upper side
_BARE_FRACTION = 0.98   # a cloud this flat is one bare plane
_SENSOR_HEIGHT = 0.2    # the sensor must be this far above a support plane for the frame warning, m


@dataclass(frozen=True)
class SupportPlane:
    """The plane a scene rests on.

    Parameters
    ----------
    up : (3,) float
        Unit normal, turned toward the points resting on it (or toward the sensor).
    offset : float
        ``up . p + offset = 0`` on the plane, metres.
    fraction : float
        Share of the finite points within 1 cm of the plane.
    tilt_deg : float
        Angle between ``up`` and the default up ``(0, 0, 1)``, degrees.
    sensor_height : float
        Signed distance of the sensor (the cloud's viewpoint) above the plane, metres.
    bare : bool
        True when nothing rests on the plane (its side then comes from the sensor).
    """

    up: np.ndarray
    offset: float
    fraction: float
    tilt_deg: float
    sensor_height: float
    bare: bool

    @property
    def camera_framed(self) -> bool:
        """Objects rest on the plane, the sensor looks at it from 20 cm or more, and it is tilted
        more than :data:`TILT_WARN_DEG` from ``(0, 0, 1)``."""
        return (not self.bare) and self.sensor_height > _SENSOR_HEIGHT and self.tilt_deg > TILT_WARN_DEG


def _finite_subset(cloud: Cloud, max_points: int) -> np.ndarray:
    pts = cloud.points
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) > max_points:  # a fixed, evenly spread subset: deterministic and cheap
        pts = pts[np.linspace(0, len(pts) - 1, max_points).astype(np.int64)]
    return pts


def _rest_side(pts: np.ndarray, on: np.ndarray, normal: np.ndarray, d: float) -> float:
    """+1 / -1 when (nearly) all off-plane points lie on that side of the plane, 0 when split or none."""
    rest = pts[~on]
    if len(rest) == 0:
        return 0.0
    s = rest @ normal + d
    if float(np.mean(s > -_SIDE_TOL)) >= _SIDE_FRACTION:
        return 1.0
    if float(np.mean(s < _SIDE_TOL)) >= _SIDE_FRACTION:
        return -1.0
    return 0.0


def support_plane(points: PointsLike, *, n_planes: int = 2) -> SupportPlane | None:
    """Find the plane the scene rests on, if there is one.

    A candidate is one of the ``n_planes`` largest planes (PROSAC, 1 cm, on a fixed subset of
    4,000 points) that holds at least 20 % of the points and has at least 95 % of the other points
    on one side; its up is turned toward them.  A cloud that is one plane (nothing resting on it)
    is turned toward the sensor (the cloud's ``viewpoint``).

    Parameters
    ----------
    points : (N, 3) float or Cloud
        Metres; non-finite rows are ignored.
    n_planes : int
        How many of the largest planes to consider, largest first.

    Returns
    -------
    SupportPlane or None
        ``None`` when no plane qualifies (a single object with the table removed, for instance).
    """
    from . import sac

    cloud = as_cloud(points)
    pts = _finite_subset(cloud, _MAX_POINTS)
    if len(pts) < 30:
        return None
    sensor = cloud.viewpoint[:3]
    planes = sac.extract_models(pts, "plane", n_models=n_planes, rng=0, threshold=_THRESHOLD,
                                max_iterations=_MAX_ITERATIONS)
    for params, mask in planes:
        fraction = float(mask.mean())
        if fraction < _MIN_FRACTION:
            break
        normal, d = np.asarray(params.normal, dtype=np.float64), float(params.d)
        side = _rest_side(pts, mask, normal, d)
        bare = side == 0.0
        if bare:
            if fraction < _BARE_FRACTION:
                continue
            side = 1.0 if float(sensor @ normal + d) >= 0 else -1.0
        up, offset = side * normal, side * d
        tilt = math.degrees(math.acos(float(np.clip(up[2], -1.0, 1.0))))
        return SupportPlane(up=up, offset=offset, fraction=fraction, tilt_deg=tilt,
                            sensor_height=float(sensor @ up + offset), bare=bare)
    return None


def _in_front_of_sensor(cloud: Cloud) -> bool:
    """Cheap pre-test of a camera frame: the points lie in front of the sensor (z > 0), most of them
    farther than 20 cm.  Robot-frame clouds of a table top (z from 0 to a few cm) fail it."""
    pts = _finite_subset(cloud, _MAX_POINTS)
    if len(pts) == 0:
        return False
    depth = (pts - cloud.viewpoint[:3])[:, 2]
    return bool(np.mean(depth > 0) > 0.95 and np.median(depth) > _SENSOR_HEIGHT)


def estimate_up(points: PointsLike) -> np.ndarray:
    """The unit up vector (against gravity) of a cloud, from its dominant support plane.

    Parameters
    ----------
    points : (N, 3) float or Cloud
        Metres.

    Returns
    -------
    (3,) float
        Unit normal of the support plane, turned toward the objects resting on it.

    Raises
    ------
    EmptyCloudError
        When no support plane is found (see :func:`support_plane`); pass ``up`` explicitly then.
    """
    plane = support_plane(points)
    if plane is None:
        raise EmptyCloudError(
            "up='auto' found no support plane (a plane holding >= 20 % of the points with the rest "
            "on one side of it); pass up=(x, y, z) explicitly"
        )
    return plane.up


def resolve_up(cloud: Cloud, up: Any, check_up: Any, *, is_default: bool) -> tuple[np.ndarray, dict[str, Any]]:
    """The up vector a planner should use, what to record in ``info``, and the frame warning.

    Parameters
    ----------
    cloud : Cloud
    up : "auto" or a 3-vector
    check_up : callable
        Validator of an explicit up (:func:`graspkit.planners.check_up`).
    is_default : bool
        True when the caller left ``up`` at its default (an explicit ``(0, 0, 1)`` is not warned about).

    Returns
    -------
    up : (3,) float
    info : dict
        ``{"up": [x, y, z], "up_source": "auto"}`` when the up was estimated, else empty (the
        default and a given up are the caller's own).

    Warns
    -----
    FrameWarning
        Once, when ``up`` is the default and the cloud looks camera-framed
        (:attr:`SupportPlane.camera_framed`).
    """
    if isinstance(up, str):
        if up != "auto":
            from ..errors import InvalidParameterError

            raise InvalidParameterError(f"up must be 'auto' or a 3-vector, got {up!r}")
        vec, source = estimate_up(cloud), "auto"
    elif is_default:
        vec, source = check_up(up), "default"
        plane = support_plane(cloud) if _in_front_of_sensor(cloud) else None
        if plane is not None and plane.camera_framed:
            warn_once(
                f"the cloud rests on a plane tilted {plane.tilt_deg:.0f} deg from the default up (0, 0, 1): "
                "it looks camera-framed. Pass up='auto' to take up from that plane "
                f"({', '.join(f'{v:+.2f}' for v in plane.up)}), or pass the true up=(x, y, z)",
                FrameWarning, stacklevel=3)
    else:
        vec, source = check_up(up), "given"
    info = {"up": [float(v) for v in vec], "up_source": source} if source == "auto" else {}
    return vec, info
