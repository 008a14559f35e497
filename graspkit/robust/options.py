"""The robust keywords every planner takes, checked once, and the pool -> rank -> truncate step.

Each planner scores a candidate pool larger than what it returns (at most :data:`POOL_SIZE`),
passes it through :func:`graspkit.robust.rank_robust` once (swept-tool collisions with the
obstacles are dropped and counted by reason, ``meta["p_success"]`` is written, the pool is sorted
by it, ties by the planner's own score), then keeps its ``max_grasps`` best.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..collision import ObstacleIndex, SweepParams
from ..errors import InvalidParameterError
from ..grasp import Grasps
from ..grippers import GripperSpec
from .params import RobustParams, check_imprecision

__all__ = ["POOL_SIZE", "RobustOptions", "robust_options", "finish_pool", "soft_chance"]

#: Most candidates a planner passes to :func:`graspkit.robust.rank_robust` in one call.
POOL_SIZE = 200


@dataclass(frozen=True)
class RobustOptions:
    """The robust keywords of a planner call (see :func:`graspkit.plan_grasps`).

    Parameters
    ----------
    obstacles : (M, 3) float, ObstacleIndex or None
        Observed points that are not the item, in the cloud frame (m); None: nothing known.
    imprecision : (float, float)
        RMS position (m) and rotation (deg) error of the arm.
    rank : {"robust", "nominal"}
        Sort by ``p_success`` (ties by the planner's score) or keep the planner's order.
    mass : float or None
        Item mass (kg); None estimates it from the segment.
    soft : bool or None
        Pinch model for soft items; None lets the planner decide (CNA with a parallel gripper
        pinches, judged as soft with the chance :func:`soft_chance`; the others grasp as rigid).
    """

    obstacles: Any = None
    imprecision: tuple[float, float] = (0.01, 2.0)
    rank: str = "robust"
    mass: float | None = None
    soft: bool | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "imprecision", check_imprecision(self.imprecision))
        if self.rank not in ("robust", "nominal"):
            raise InvalidParameterError(f"rank must be 'robust' or 'nominal', got {self.rank!r}")
        if self.mass is not None:
            ok = isinstance(self.mass, (int, float, np.integer, np.floating)) and not isinstance(self.mass, bool)
            if not ok or not np.isfinite(self.mass) or self.mass <= 0:
                raise InvalidParameterError(f"mass must be None or a finite mass > 0 kg, got {self.mass!r}")
        if self.soft is not None and not isinstance(self.soft, (bool, np.bool_)):
            raise InvalidParameterError(f"soft must be None, True or False, got {self.soft!r}")
        obs = self.obstacles
        if obs is not None and not isinstance(obs, ObstacleIndex):
            try:
                arr = np.asarray(obs, dtype=np.float64)
            except (TypeError, ValueError):
                raise InvalidParameterError(f"obstacles must be an (M, 3) array of points (m), got "
                                            f"{type(obs).__name__}") from None
            if arr.size == 0:
                arr = np.zeros((0, 3))
            if arr.ndim != 2 or arr.shape[1] != 3:
                raise InvalidParameterError(f"obstacles must be an (M, 3) array of points (m), got shape {arr.shape}")
            arr = arr[np.isfinite(arr).all(axis=1)]
            object.__setattr__(self, "obstacles", ObstacleIndex(arr, SweepParams().cell) if len(arr) else None)


def robust_options(obstacles: Any = None, imprecision: Any = (0.01, 2.0), rank: str = "robust",
                   mass: float | None = None, soft: bool | None = None) -> RobustOptions:
    """Check the robust keywords once (an ``ObstacleIndex`` is reused as it is)."""
    return RobustOptions(obstacles, imprecision, rank, mass, soft)


def soft_chance(points: Any, up: Any = (0.0, 0.0, 1.0), params: RobustParams | None = None) -> float:
    """Chance that an unnamed item is soft: the catalog's share, or more where the segment looks soft.

    ``max(params.soft_share, softness(points))``: the share of deformable items among the catalog
    items (0.25) when geometry says nothing, raised by the geometric softness score
    (:func:`graspkit.robust.softness.softness`: rough, off-plane or holed surfaces).

    Parameters
    ----------
    points : (N, 3) float
        The item's segment (m).
    up : (3,) float

    Returns
    -------
    float
        In ``[soft_share, 1]``.
    """
    from .softness import softness

    p = params or RobustParams()
    pts = np.asarray(points, dtype=np.float64)
    geo = softness(pts, up=up)[0] if len(pts) >= 10 else 0.0
    return float(max(p.soft_share, geo))


def finish_pool(pool: Grasps, points: Any, gripper: GripperSpec, options: RobustOptions, *, up: Any,
                rng: None | int | np.random.Generator, max_grasps: int, soft: bool = False,
                floor_height: float | None = None, segment: Any = None) -> Grasps:
    """Rank a planner's candidate pool by ``p_success`` and keep its ``max_grasps`` best.

    Parameters
    ----------
    pool : Grasps
        The planner's candidates, in its own order (at most :data:`POOL_SIZE` are ranked).
    points : (N, 3) float
        The item's segment.
    gripper : GripperSpec
    options : RobustOptions
    up : (3,) float
    rng : None, int or Generator
        Seeds the perturbations.
    max_grasps : int
        Longest list returned.
    soft : bool
        The planner placed pinches for a soft item.  With ``options.soft`` None (the caller did not
        say) they are judged as soft with the chance :func:`soft_chance` and as rigid antipodal
        grasps otherwise; with ``options.soft`` True, as soft.
    floor_height : float, optional
        Support height along ``up``.
    segment : (N, 3) float, optional
        The item's segment as observed (before the planner's downsampling), for the softness
        score; default ``points``.

    Returns
    -------
    Grasps
        Best first, with ``meta["p_success"]``, ``info["dropped"]`` (counts by reason),
        ``info["pool"]`` (candidates ranked) and ``info["ranking"]``.
    """
    from . import rank_robust

    head = pool.take(np.arange(min(len(pool), POOL_SIZE))) if len(pool) > POOL_SIZE else pool
    head.info = dict(pool.info)
    n = len(head)
    share: bool | float | None = options.soft if gripper.is_suction else bool(soft)  # suction: None is the prior
    if soft and options.soft is None and not gripper.is_suction:  # pinches the caller did not ask for: the item may well be rigid
        share = soft_chance(points if segment is None else segment, up)
    out = rank_robust(head, points, gripper, obstacles=options.obstacles, imprecision=options.imprecision, rng=rng,
                      up=up, mass=options.mass, soft=share, rank=options.rank, floor_height=floor_height)
    info = dict(out.info)
    if len(out) > max_grasps:
        out = out.take(np.arange(max_grasps))
    info["pool"] = int(n)
    info.setdefault("dropped", {})
    info.setdefault("ranking", options.rank)
    out.info = info
    return out
