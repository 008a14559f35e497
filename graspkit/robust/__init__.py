"""Chance of success of a grasp under the robot's imprecision, from the observed cloud only.

The arm does not execute the nominal pose.  Following Dex-Net's robust quality, a grasp's
``p_success`` is the mean, over ``K`` perturbed poses, of a per-pose success in [0, 1]; the
per-pose success is a product of independent factors, each in [0, 1]:

* **suction**: the lip annulus against the observed surface (every lip direction seals, the
  surface under the lip is planar, the cup follows its tilt) times the pull-off wrench (suction
  force against the weight's pull, the peel moment of the lever arm to the estimated centre of
  mass, shear and twist against lip friction);
* **two fingers**: the swept open fingers and body clear the item's own points (outside the
  closing region) and the obstacles, there are contacts in the closing region, and both contact
  normals lie inside the friction cone;
* **soft items** (two fingers): the fingertips end inside the material and above the support;
  with ``soft`` a chance in (0, 1) (an item of unknown material), the per-pose success is
  ``soft * pinch + (1 - soft) * antipodal``.

Without ``mass``, the suction wrench factor is the chance, under a log-normal density prior, that
the item is lighter than the seal's critical mass over the safety factor; every suction success
also carries the chance that the surface is not porous.

Perturbations are drawn once per call and reused for every grasp: a translation in the cloud frame
and a rotation about the tool centre point, Gaussian, with RMS magnitudes ``imprecision =
(position_m, rotation_deg)``, in antithetic pairs (``+e`` and ``-e``) to halve the sampling noise.
The same seed gives the same result; scaling the imprecision scales the same draws.

The constants, their sources and the model's blind spots are in ``docs/robust.md``.

References
----------
Mahler et al., "Dex-Net 2.0" (RSS 2017) and "Dex-Net 3.0" (ICRA 2018: suction seal and wrench);
thesis sections 3.2.1 (Tables 3.1, 3.2), 5.2 (CNA + Pincher on soft items) and 5.3 (1 cm error).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..cloud.filters import voxel_downsample
from .._threads import blas_limit
from ..cloud.types import PointsLike, as_points
from ..collision import REASON_NAMES, ObstacleIndex, SweepParams, Walls, half_openings, swept_collisions
from ..errors import InvalidParameterError
from ..grasp import Grasps
from ..grippers import GripperSpec, get_gripper
from .fingers import parallel_success
from .params import (RobustParams, check_imprecision, check_up, estimate_mass, perturbations,
                     support_level)
from .soft import SoftPinch, soft_pinch, soft_pinch_success
from .suction import suction_success
from ..visibility import FRAME_COVERAGE, UnseenSpace

__all__ = ["RobustParams", "perturbations", "estimate_mass", "p_success", "rank_robust", "soft_share", "SoftPinch",
           "soft_pinch", "soft_pinch_success"]

def soft_share(soft: bool | float | None) -> float:
    """The chance that the item is soft, from ``soft`` (True = 1, False or None = 0, or a share in [0, 1])."""
    if soft is None:
        return 0.0
    if isinstance(soft, (bool, np.bool_)):
        return float(soft)
    if isinstance(soft, (int, float, np.integer, np.floating)) and np.isfinite(soft) and 0.0 <= soft <= 1.0:
        return float(soft)
    raise InvalidParameterError(f"soft must be True, False or a chance in [0, 1], got {soft!r}")


def p_success(
    poses: Any,
    points: PointsLike,
    gripper: str | GripperSpec,
    *,
    widths: Any = None,
    obstacles: Any = None,
    walls: Walls | None = None,
    imprecision: Any = (0.01, 2.0),
    samples: int = 16,
    rng: None | int | np.random.Generator = None,
    up: Any = (0.0, 0.0, 1.0),
    mass: float | None = None,
    soft: bool | float | None = None,
    floor_height: float | None = None,
    params: RobustParams | None = None,
    sweep: SweepParams | None = None,
) -> dict[str, np.ndarray]:
    """Chance of success of each grasp under the arm's imprecision.

    Parameters
    ----------
    poses : (M, 4, 4) float
        ``tool2cloud`` grasp poses.
    points : (N, 3) float
        The item's segment (cloud frame, metres).
    gripper : str or GripperSpec
    widths : (M,) float, optional
        Finger openings on the approach (default the maximum; ignored for suction).
    obstacles : (P, 3) float or ObstacleIndex, optional
        The rest of the frame (two fingers: cleared at every perturbed pose).
    walls : Walls, optional
        Workspace walls (two fingers: cleared at every perturbed pose).
    imprecision : (float, float)
        RMS position (m) and rotation (deg) error of the arm.
    samples : int
        K perturbed poses.
    rng : None, int or Generator
    up : (3,) float
    mass : float, optional
        Item mass (kg); default from the segment (:func:`estimate_mass`).
    soft : bool, float or None
        The chance that the item is soft.  Two fingers: True (1): the pinch model alone; False (0)
        or None: the rigid antipodal model alone; in between, the per-pose success is
        ``soft * pinch + (1 - soft) * antipodal`` (an item of unknown material).  Suction: it sets
        the chance that the surface leaks (:meth:`RobustParams.porous_chance`); None (unknown)
        takes the catalog's ``params.soft_share``.
    floor_height : float, optional
        Support height along ``up`` (soft items and the mass estimate); default
        :func:`support_level` of the segment and the ``obstacles`` around it.
    params : RobustParams, optional
    sweep : SweepParams, optional
        The swept-volume constants (stand-off, margin).

    Returns
    -------
    dict of str to (M,) float
        ``p_success`` and the mean factors (``coverage``, ``overhang``, ``planarity``, ``wrench_use``
        for suction; ``clear``, ``contact_angle_deg``, ``width`` for two fingers).
    """
    p = params or RobustParams()
    sw = sweep or SweepParams()
    g = get_gripper(gripper)
    u = check_up(up)
    pts = as_points(points, name="points", min_points=1)
    P, half_w = half_openings(poses, g, widths)
    if mass is not None and (not np.isfinite(mass) or mass <= 0):
        raise InvalidParameterError(f"mass must be a finite mass > 0 kg, got {mass!r}")
    share = soft_share(soft)
    dp, dR = perturbations(imprecision, samples, rng)
    M = len(P)
    if M == 0:
        return {"p_success": np.zeros(0)}
    with blas_limit(1):
        seg = voxel_downsample(pts, p.voxel) if len(pts) > 1 else pts
        floor = support_level(pts, u, floor_height, obstacles)
        if g.is_suction:
            m, com = estimate_mass(pts, up=u, floor_height=floor, params=p)
            out = suction_success(P, ObstacleIndex(seg, 0.01), g, u, float(mass) if mass else m, com, dp, dR, p,
                                  spread=0.0 if mass else p.density_log_sd, soft=None if soft is None else share)
        else:
            out = {}
            if share < 1.0:
                obs = None
                if obstacles is not None:
                    obs = obstacles if isinstance(obstacles, ObstacleIndex) else ObstacleIndex(obstacles, sw.cell)
                out = parallel_success(P, half_w, ObstacleIndex(seg, sw.cell), obs, g, dp, dR, p, sw, walls)
            if share > 0.0:  # the pinch model, weighted by the chance that the item is soft
                pinch = soft_pinch_success(P, seg, g, dp=dp, dR=dR, up=u, widths=2 * half_w,
                                           floor_height=floor, params=p)
                out["success"] = share * pinch + (1.0 - share) * out["success"] if out else pinch
    res = {"p_success": np.clip(out["success"].mean(axis=1), 0.0, 1.0)}
    for k, v in out.items():
        if k != "success":  # the mean of each factor over the poses where it is defined (NaN where none is)
            ok = np.isfinite(v)
            n = ok.sum(axis=1)
            res[k] = np.where(n > 0, np.where(ok, v, 0.0).sum(axis=1) / np.maximum(n, 1), np.nan)
    return res


def rank_robust(
    grasps: Grasps,
    points: PointsLike,
    gripper: str | GripperSpec | None = None,
    *,
    obstacles: Any = None,
    walls: Walls | None = None,
    imprecision: Any = (0.01, 2.0),
    samples: int = 16,
    rng: None | int | np.random.Generator = None,
    up: Any = (0.0, 0.0, 1.0),
    mass: float | None = None,
    soft: bool | float | None = None,
    rank: str = "robust",
    floor_height: float | None = None,
    params: RobustParams | None = None,
    sweep: SweepParams | None = None,
) -> Grasps:
    """Drop the grasps whose tool hits an obstacle and rank the rest by ``p_success``.

    1. The nominal swept tool (:func:`graspkit.collision.swept_collisions`, from the pre-grasp to
       the grasp, fingers at the grasp's width) is tested against ``obstacles`` and ``walls``, and,
       where the obstacles are a whole frame, against the space the camera did not see
       (:class:`graspkit.collision.UnseenSpace`; ``sweep.unseen=False`` turns it off); the grasps
       that hit are dropped, and ``info["dropped"]`` counts them by reason (fingers, cup, body,
       wall, unseen).  A soft pinch keeps ``floor_clearance`` from the obstacles instead of the margin.
    2. :func:`p_success` writes ``meta["p_success"]``.
    3. ``rank="robust"`` sorts by ``p_success`` rounded to 0.001 (differences below one in a
       thousand are noise of the K samples), best first, and among equals keeps the planner's own
       order of ``scores`` (higher first, stable).  ``rank="nominal"`` keeps the planner's order.
       Scores are not changed.

    Parameters
    ----------
    grasps : Grasps
        A planner's result on ``points``.
    points : (N, 3) float
        The item's segment.
    gripper : str or GripperSpec, optional
        Default ``grasps.gripper``.
    obstacles, walls, imprecision, samples, rng, up, mass, soft, floor_height, params, sweep
        As for :func:`p_success`.
    rank : {"robust", "nominal"}

    Returns
    -------
    Grasps
        The kept grasps with ``meta["p_success"]``; empty with ``info["reason"]`` when all hit.
    """
    if rank not in ("robust", "nominal"):
        raise InvalidParameterError(f"rank must be 'robust' or 'nominal', got {rank!r}")
    if not isinstance(grasps, Grasps):
        raise InvalidParameterError(f"grasps must be a Grasps, got {type(grasps).__name__}")
    g = get_gripper(gripper if gripper is not None else (grasps.gripper or "pincher"))
    p = params or RobustParams()
    sw = sweep or SweepParams()
    check_imprecision(imprecision)
    if not len(grasps):
        return grasps.with_meta(p_success=np.zeros(0))
    widths = None if g.is_suction else np.where(np.isfinite(grasps.widths), np.minimum(grasps.widths, g.max_opening),
                                                g.max_opening)
    nominal = sw if not (soft_share(soft) > 0 and not g.is_suction) else replace(
        sw, margin=min(sw.margin, p.floor_clearance))
    obs = unseen = None
    if obstacles is not None:
        obs = obstacles if isinstance(obstacles, ObstacleIndex) else ObstacleIndex(obstacles, sw.cell)
        u = check_up(up)
        pts = as_points(points, name="points", min_points=1)
        floor_height = support_level(pts, u, floor_height, obs)  # once, for the unseen space and p_success
        if sw.unseen and len(obs):
            unseen = UnseenSpace(obs, u, item=pts, support=floor_height)
            unseen = unseen if unseen.coverage >= FRAME_COVERAGE else None
    hits = swept_collisions(grasps.poses, g, obs, widths=widths, walls=walls, unseen=unseen, params=nominal)
    dropped = {name: int((hits.reason == code).sum()) for code, name in REASON_NAMES.items()}
    kept = grasps.filter(~hits.hit)
    info = dict(grasps.info)
    info["dropped"] = dropped
    info["imprecision"] = [float(v) for v in imprecision]
    info["ranking"] = rank
    if not len(kept):
        return Grasps.empty(f"every grasp's swept tool hits an obstacle ({hits.counts()})", method=grasps.method,
                            gripper=grasps.gripper, **{k: v for k, v in info.items() if k != "reason"})
    res = p_success(kept.poses, points, g, widths=None if widths is None else widths[~hits.hit], obstacles=obs,
                    walls=walls, imprecision=imprecision, samples=samples, rng=rng, up=up, mass=mass, soft=soft,
                    floor_height=floor_height, params=p, sweep=sw)
    out = kept.with_meta(p_success=res["p_success"])
    out.info = info
    if rank == "robust":
        order = np.lexsort((-out.scores, -np.round(res["p_success"], 3)))
        out = out.take(order)
        out.info = info
    return out

