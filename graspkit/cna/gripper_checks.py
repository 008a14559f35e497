"""CNA's gripper checks: the tool patches, the seal / footprint and tilt tests, and the grasps of a tier.

:func:`evaluate_tier` runs, for the candidate contacts of one tier (all of them, or the points near
the shape's centroid), the patch statistics under the tool (:func:`graspkit.cna.candidates.patch_normals`),
the vacuum seal or Pincher footprint test, the tilt test, the stow wall clearance and the seal
quality, and returns the grasps that pass.

References
----------
Thesis section 3.1.3 (Figures 3.7-3.9), sections 5.2-5.3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..grippers import GripperSpec
from . import quality, stow
from .candidates import patch_normals, stow_approaches
from .params import CNAParams
from .shape import ShapeFit, model_normals

__all__ = ["PatchContext", "tool_geometry", "rim_support", "centre_on_patch", "gripper_test", "tilt_test",
           "build_grasps", "evaluate_tier"]

#: Mean-shift steps of ``centre_on_patch`` (two take a contact to within ~1 mm of a 3 cm face's midline).
MEAN_SHIFT_STEPS = 2


def tool_geometry(spec: GripperSpec, p: CNAParams) -> dict[str, float]:
    """Radii of the tool patches (m): ``rim`` (support), ``seal`` (planarity contour), ``margin``,
    ``support_tol`` (slab of the support points) and ``tool_radius`` (wall clearance)."""
    if spec.is_suction:
        v = p.vacuum
        rim = v.patch_radius if v.patch_radius is not None else (spec.cup_radius or 0.0175)
        hole = spec.cup_inner_diameter / 2 if spec.cup_inner_diameter else 0.0
        seal = v.seal_radius if v.seal_radius is not None else (0.5 * (hole + rim) if hole else rim)
        return {"rim": rim, "seal": min(seal, rim), "margin": v.edge_margin, "support_tol": v.max_patch_step,
                "tool_radius": rim}
    q = p.pincher
    rim = q.footprint_radius if q.footprint_radius is not None else max(spec.outer_width / 2, 0.005)
    return {"rim": rim, "seal": min(rim, 0.0175), "margin": 0.0, "support_tol": q.support_tolerance,
            "tool_radius": max(spec.outer_width / 2, spec.finger_depth / 2)}


@dataclass(frozen=True)
class PatchContext:
    """What every patch query of one tier shares.

    Attributes
    ----------
    points : (N, 3) float
        The downsampled segment (m).
    tree : cKDTree
        Tree over ``points``.
    spacing : float
        Point spacing (m).
    reference : (3,) float
        The roll reference (tangent x hint).
    geo : dict
        :func:`tool_geometry` of the gripper.
    weights : (N,) float or None
        Point weights (voxel counts).
    """

    points: np.ndarray
    tree: cKDTree
    spacing: float
    reference: np.ndarray
    geo: dict
    weights: np.ndarray | None = None


def rim_support(ctx: PatchContext, centers: np.ndarray, normals: np.ndarray, *, centroid_only: bool = False) -> Any:
    """The surface under the tool's rim at ``centers`` (M, 3): points near the tangent plane only
    (not a face beyond an edge); see :func:`graspkit.cna.candidates.patch_normals`."""
    return patch_normals(ctx.tree, ctx.points, centers, ctx.geo["rim"], spacing=ctx.spacing,
                         reference_normals=normals, tangent_x=ctx.reference,
                         margin=0.0 if centroid_only else ctx.geo["margin"], weights=ctx.weights,
                         height=ctx.geo["support_tol"], centroid_only=centroid_only)


def centre_on_patch(ctx: PatchContext, fit: ShapeFit, centers: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean-shift ``steps`` times: move each contact to the centroid of the surface under its rim,
    in the tangent plane, so narrow faces are taken on their midline and contacts step back from
    edges.  Returns the new centres (M, 3) and the shape's normals there (M, 3)."""
    ref_n = model_normals(fit, centers)
    for _ in range(steps):
        shift = rim_support(ctx, centers, ref_n, centroid_only=True) - centers
        shift -= np.einsum("mi,mi->m", shift, ref_n)[:, None] * ref_n
        centers = centers + np.where(np.isfinite(shift), shift, 0.0)
        ref_n = model_normals(fit, centers)
    return centers, ref_n


def gripper_test(spec: GripperSpec, p: CNAParams, fit: ShapeFit, st: Any, sup: Any,
                 deviation: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """Vacuum seal test or Pincher footprint test per candidate.

    Returns
    -------
    ok : (M,) bool
    violation : (M,) float
        How far each candidate misses the test (0 = passes; 1e3 where undefined).
    reason : str
        The message when no candidate passes.
    """
    if spec.is_suction:
        v = p.vacuum
        max_dev = np.deg2rad(v.max_normal_deviation_deg)
        violation = (np.maximum(st.rms / v.max_patch_rms - 1, 0) + np.maximum(st.step / v.max_patch_step - 1, 0)
                     + np.maximum(deviation / max_dev - 1, 0) + np.maximum(v.min_lip_coverage - sup.coverage, 0)
                     + np.maximum(v.min_lip_spread - sup.spread, 0))
        ok = (violation == 0) & (st.count >= 5)
        reason = (f"no point of the {fit.kind} passes the vacuum seal test (patch rms <= {v.max_patch_rms} m, "
                  f"step <= {v.max_patch_step} m, lip coverage >= {v.min_lip_coverage}, lip spread >= "
                  f"{v.min_lip_spread}, normal deviation <= {v.max_normal_deviation_deg} deg)")
    else:
        violation = np.maximum(p.pincher.min_footprint_coverage - sup.coverage, 0)
        ok = (violation == 0) & (sup.count >= 3)
        reason = (f"no point of the {fit.kind} has material under the whole Pincher footprint "
                  f"(coverage >= {p.pincher.min_footprint_coverage})")
    return ok, np.where(np.isfinite(violation), violation, 1e3), reason


def tilt_test(p: CNAParams, up_dot: np.ndarray) -> tuple[np.ndarray, str]:
    """Pick: the surface normal within ``max_tilt_deg`` of up; stow: any normal that is not sideways
    or down.  Returns the (M,) bool mask and the message when none passes."""
    if p.mode == "pick":
        return (up_dot >= np.cos(np.deg2rad(p.pick.max_tilt_deg)),
                f"no surface normal within max_tilt_deg={p.pick.max_tilt_deg} of up")
    return up_dot > 0.05, "every surface normal faces sideways or down"


@dataclass(frozen=True)
class _TierStats:
    cand: np.ndarray
    normal: np.ndarray
    deviation: np.ndarray
    violation: np.ndarray
    st: Any
    sup: Any


def build_grasps(idx: np.ndarray, t: _TierStats, *, ctx: PatchContext, up: np.ndarray, p: CNAParams,
                 spec: GripperSpec) -> tuple[dict | None, str]:
    """The grasps (approach, position, quality terms) of the candidates ``idx`` of a tier.

    Returns the grasp arrays (None when none is left) and the reason when none is left.
    """
    if len(idx) == 0:
        return None, ""
    n, st, sup = t.normal, t.st, t.sup
    if p.mode == "stow":
        rows, approach, app_dev, wall = stow_approaches(n[idx], up, ctx.reference, p)
    else:
        rows = np.arange(len(idx))
        approach, app_dev = -n[idx], np.zeros(len(idx))
        wall = np.zeros(len(idx), dtype=np.int64)
    sel = idx[rows]
    if p.stow.tote is not None and len(sel):
        margin_w = p.stow.wall_margin if p.stow.wall_margin is not None else ctx.geo["tool_radius"]
        clear = stow.wall_clearance(st.centroid[sel], approach, up, p.stow.tote, p.stow.clearance_length)
        keep = clear >= margin_w
        sel, approach, app_dev, wall = sel[keep], approach[keep], app_dev[keep], wall[keep]
    if len(sel) == 0:
        return None, ("every grasp is too close to a tote wall for the tool's path (or no stow basis "
                      "option fits the surface)")
    nn = n[sel]
    # the contact: the centroid of the surface under the rim, put on the fitted patch plane
    c_sup = sup.centroid[sel]
    position = c_sup - np.einsum("mi,mi->m", c_sup - st.centroid[sel], nn)[:, None] * nn
    dev_total = np.maximum(t.deviation[sel], app_dev)
    if spec.is_suction:
        seal = quality.seal_quality(sup.coverage[sel], st.rms[sel], dev_total, max_rms=p.vacuum.max_patch_rms,
                                    max_deviation=np.deg2rad(p.vacuum.max_normal_deviation_deg),
                                    margin_coverage=quality.margin_factor(sup.clearance[sel], ctx.geo["seal"],
                                                                          ctx.geo["margin"]),
                                    spread=sup.spread[sel])
    else:
        seal = np.clip(sup.coverage[sel], 0.0, 1.0) * np.clip(1.0 - app_dev / (np.pi / 2), 0.0, 1.0)
    return {"approach": approach, "position": position, "surface_normal": nn, "seal": seal,
            "rms": st.rms[sel], "step": st.step[sel], "coverage": sup.coverage[sel], "spread": sup.spread[sel],
            "clearance": sup.clearance[sel],
            "deviation": dev_total, "wall": wall, "point_index": t.cand[sel], "violation": t.violation[sel]}, ""


def evaluate_tier(pts: np.ndarray, cand: np.ndarray, *, tree: cKDTree, spacing: float, fit: ShapeFit,
                  up: np.ndarray, reference: np.ndarray, p: CNAParams, spec: GripperSpec, geo: dict[str, float],
                  weights: np.ndarray | None = None) -> dict:
    """Patch statistics, gripper and tilt tests, and the grasps (pick or stow) of one tier.

    Returns a dict with ``normal`` and ``ok`` per candidate, ``grasps`` (None when nothing
    passes) with the ``reason``, and ``relaxed``: the grasps of the candidates that passed all but
    the gripper test (None when there are none).
    """
    ctx = PatchContext(pts, tree, spacing, reference, geo, weights)
    centers, ref_n = centre_on_patch(ctx, fit, pts[cand], MEAN_SHIFT_STEPS if p.centroid.centre_on_patch else 0)
    sup = rim_support(ctx, centers, ref_n)
    # vacuum: planarity on the lip's mid contour, in a tall slab so a knob rising under the lip
    # counts; Pincher: the surface's mean orientation under the fingertips
    st = patch_normals(tree, pts, centers, geo["seal"], spacing=spacing, reference_normals=ref_n,
                       tangent_x=reference, weights=weights,
                       height=geo["rim"] if spec.is_suction else geo["support_tol"])
    n = st.normal
    deviation = np.arccos(np.clip(np.einsum("mi,mi->m", n, ref_n), -1.0, 1.0))
    grip_ok, violation, grip_reason = gripper_test(spec, p, fit, st, sup, deviation)
    tilt_ok, tilt_reason = tilt_test(p, n @ up)
    ok = grip_ok & tilt_ok
    out: dict[str, Any] = {"normal": n, "grasps": None, "relaxed": None, "ok": ok}
    stats = _TierStats(cand, n, deviation, violation, st, sup)
    grasps, why = build_grasps(np.flatnonzero(ok), stats, ctx=ctx, up=up, p=p, spec=spec)
    if grasps is not None:
        out["grasps"] = grasps
        out["reason"] = ""
        return out
    if not tilt_ok.any():
        out["reason"] = tilt_reason
        return out
    out["reason"] = why or grip_reason
    if p.centroid.relax_when_empty:
        relaxed, _ = build_grasps(np.flatnonzero(tilt_ok & (st.count >= 3) & np.isfinite(st.rms)), stats,
                                  ctx=ctx, up=up, p=p, spec=spec)
        out["relaxed"] = relaxed
    return out
