"""HAF detection: which windows to test, SVM smoothing, best cells, and grasps.

For every roll, a window is tested only where its grasp centre lies inside the search rectangle
(minus a margin) and its 8 x 8 neighbourhood holds height data.  The SVM decision values of the
tested windows are smoothed over a 5 x 9 neighbourhood (5 cells along the closing axis, 9 along
the jaws) with the centre weighted most, as haf_grasping does.  Cells are ranked by the smoothed
value; a run of equal values along the jaw axis is represented by its middle cell, the longest
run winning ties.  The best cells, thinned by non-maximum suppression, become ``Grasps``: the
position is the cell centre at the grasp height (``grasp_depth`` below the highest point between
the fingers, but above the support plane), z is the approach, x the closing direction of the
roll.  Roll compensation for a robot wrist is not applied here.

References
----------
Thesis section 3.1.1 and Figure 3.4; haf_grasping ``calc_grasppoints_action_server.cpp``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from ..grasp import Grasps
from ..grippers import GripperSpec
from ..transforms import pose_from_rt
from .classifier import HAFModel
from .features import FeatureSet, haf_features
from .grid import HeightGrids
from .params import HAFDetectParams

__all__ = ["SMOOTHING_KERNEL", "evaluated_windows", "smooth_values", "rank_cells", "hand_cells",
           "top_between_fingers", "grasp_heights", "material_margin",
           "cell_poses", "HAFResult", "detect"]

#: 5 x 9 smoothing weights (rows: closing axis, columns: jaw axis); the centre weighs most.
SMOOTHING_KERNEL = np.array(
    [[0, 0, 1, 2, 3, 2, 1, 0, 0],
     [0, 0, 2, 3, 4, 3, 2, 0, 0],
     [2, 2, 3, 4, 55, 4, 3, 2, 2],
     [0, 0, 2, 3, 4, 3, 2, 0, 0],
     [0, 0, 1, 2, 3, 2, 1, 0, 0]], dtype=np.float64)


def evaluated_windows(grids: HeightGrids, search_area: tuple[float, float], params: HAFDetectParams) -> np.ndarray:
    """``(R, H, W)`` bool: the cells whose window is evaluated.

    A cell qualifies when (a) its 14 x 14 window lies inside the grid, (b) its centre lies in the
    search rectangle (fixed in the cloud frame, so rotated in each rolled grid) shrunk by
    ``search_margin``, and (c) the heights in its ``occupancy_cells`` square sum to more than
    ``occupancy_min`` (no evaluation where there is no data).
    """
    R, H, W = grids.shape
    half = params.window // 2
    rr, ii, jj = np.meshgrid(np.arange(R), np.arange(H), np.arange(W), indexing="ij")
    ok = (ii >= half) & (ii <= H - half) & (jj >= half) & (jj <= W - half)
    xy = grids.base_coordinates(rr.ravel(), ii.ravel(), jj.ravel()).reshape(R, H, W, 2)
    lim = np.asarray(search_area, dtype=float) / 2 - params.search_margin
    ok &= (np.abs(xy[..., 0]) <= lim[0] + 1e-9) & (np.abs(xy[..., 1]) <= lim[1] + 1e-9)
    k = params.occupancy_cells // 2
    ii_img = grids.integral
    occ = np.zeros((R, H, W))
    a0, a1 = np.clip(np.arange(H) - k, 0, H), np.clip(np.arange(H) + k, 0, H)
    b0, b1 = np.clip(np.arange(W) - k, 0, W), np.clip(np.arange(W) + k, 0, W)
    occ = (ii_img[:, a1][:, :, b1] - ii_img[:, a0][:, :, b1] - ii_img[:, a1][:, :, b0] + ii_img[:, a0][:, :, b0])
    ok &= occ > params.occupancy_min
    return ok


def smooth_values(values: np.ndarray, tested: np.ndarray, params: HAFDetectParams) -> np.ndarray:
    """Smooth SVM values over the 5 x 9 kernel; untested cells count as ``unevaluated_value``.

    Returns ``(R, H, W)`` weighted means (kernel normalised to sum 1), ``-inf`` where untested.
    """
    v = np.where(tested, values, params.unevaluated_value)
    k = SMOOTHING_KERNEL / SMOOTHING_KERNEL.sum()
    s = ndimage.correlate(v, k[None], mode="constant", cval=params.unevaluated_value)
    return np.where(tested, s, -np.inf)


def rank_cells(smoothed: np.ndarray, tie_tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidate cells, best first, with the longest-run tie rule.

    Consecutive finite cells along the jaw axis (last axis) whose values differ by at most
    ``tie_tol`` form a run; each run is represented by its middle cell
    (``start + (length - 1) // 2``).  Runs are ordered by value, then by length (longer first).

    Returns
    -------
    cells : (K, 3) int
        ``(roll, row, col)`` of each run's representative.
    values : (K,) float
        Their smoothed values.
    lengths : (K,) int
        Run lengths.
    """
    R, H, W = smoothed.shape
    flat = smoothed.reshape(-1, W)
    fin = np.isfinite(flat)
    prev = np.concatenate([np.full((len(flat), 1), np.nan), flat[:, :-1]], axis=1)
    with np.errstate(invalid="ignore"):
        same = fin & np.isfinite(prev) & (np.abs(flat - np.where(np.isfinite(prev), prev, 0.0)) <= tie_tol)
    start = fin & ~same
    line, col = np.nonzero(start)
    if not len(line):
        return np.zeros((0, 3), int), np.zeros(0), np.zeros(0, int)
    # run lengths: next start or first break after each start
    run_id = np.cumsum(start.ravel()) - 1
    member = (fin.ravel())
    length = np.bincount(run_id[member & (run_id >= 0)], minlength=len(line))
    mid = col + (length - 1) // 2
    vals = flat[line, col]
    order = np.lexsort((-length, -vals))
    roll, row = np.divmod(line[order], H)
    return np.stack([roll, row, mid[order]], axis=1), vals[order], length[order]


def hand_cells(gripper: GripperSpec, cell: float) -> tuple[int, int, int]:
    """The hand's footprint in cells around a grasp centre.

    Returns
    -------
    a : int
        Cells ``|di| <= a`` along the closing axis lie wholly between the open fingers.
    t : int
        The fingers occupy ``a < |di| <= a + t``.
    b : int
        The fingers span ``|dj| <= b`` along the jaw axis.
    """
    half = 0.5 * gripper.max_opening
    a = max(int(np.floor((half - 0.5 * cell) / cell + 1e-9)), 0)
    t = max(int(np.ceil(gripper.finger_thickness / cell - 1e-9)), 1)
    b = max(int(np.floor(0.5 * gripper.finger_depth / cell + 0.5)), 0)
    return a, t, b


def top_between_fingers(grids: HeightGrids, gripper: GripperSpec) -> np.ndarray:
    """``(R, H, W)`` highest cell between the open fingers (:func:`hand_cells`) of a grasp on each cell."""
    a, _, b = hand_cells(gripper, grids.cell_size)
    return ndimage.maximum_filter(grids.heights, size=(1, 2 * a + 1, 2 * b + 1), mode="constant", cval=0.0)


def grasp_heights(grids: HeightGrids, gripper: GripperSpec, params: HAFDetectParams,
                  top: np.ndarray | None = None) -> np.ndarray:
    """``(R, H, W)`` fingertip heights above the support plane for a grasp centred on each cell.

    ``grasp_depth`` below the highest cell between the open fingers (:func:`top_between_fingers`,
    or ``top`` if given), but no deeper than ``max_depth_fraction`` of that height (half-way down
    on an item lower than 4 cm), and never below ``floor_clearance``.
    """
    top = top_between_fingers(grids, gripper) if top is None else top
    depth = np.minimum(params.grasp_depth, params.max_depth_fraction * np.maximum(top, 0.0))
    return np.maximum(top - depth, params.floor_clearance)


def material_margin(top: np.ndarray, heights: np.ndarray, cells: np.ndarray, margin_cells: int,
                    bite: float) -> np.ndarray:
    """``(K,)`` bool: the hand of each cell still closes on material when shifted by the arm's error.

    Parameters
    ----------
    top : (R, H, W) float
        Highest cell between the open fingers (:func:`top_between_fingers`), m above the support.
    heights : (K,) float
        Fingertip heights of the candidate grasps (m above the support).
    cells : (K, 3) int
        Their ``(roll, row, col)``.
    margin_cells : int
        Largest shift (cells) along both axes of the roll's grid; 0 keeps every candidate.
    bite : float
        Material (m) that must rise above the fingertips at every shift.

    Returns
    -------
    (K,) bool
        True where the lowest ``top`` over the ``(2 n + 1) x (2 n + 1)`` shifted hands is at least
        ``heights + bite``: the tips, held at the planned height, meet material wherever the hand
        lands within the margin (a 2 deg roll error moves the jaws' ends by 1 mm, far below a cell,
        so only shifts are tested).
    """
    if margin_cells <= 0 or not len(cells):
        return np.ones(len(cells), dtype=bool)
    n = 2 * int(margin_cells) + 1
    low = ndimage.minimum_filter(top, size=(1, n, n), mode="constant", cval=0.0)
    return low[cells[:, 0], cells[:, 1], cells[:, 2]] >= heights + bite


def cell_poses(grids: HeightGrids, roll_index: np.ndarray, rows: np.ndarray, cols: np.ndarray,
               heights: np.ndarray) -> np.ndarray:
    """``(M, 4, 4)`` tool2cloud poses of grasps centred on cells at the given heights above the base.

    x = the roll's closing direction, z = the approach, origin = cell centre at that height.
    """
    return pose_from_rt(grids.rotations(roll_index), grids.cell_points(roll_index, rows, cols, heights))


def _blas_threads(n: int | None) -> Any:
    """A context limiting BLAS threads to ``n`` (process-wide and thread-safe, see ``graspkit._threads``)."""
    from .._threads import blas_limit

    return blas_limit(n)


@dataclass
class HAFResult:
    """Everything detection computed, for plots and diagnostics.

    Attributes
    ----------
    grids : HeightGrids
    tested : (R, H, W) bool
        Cells whose window was evaluated.
    values : (R, H, W) float
        Raw SVM decision values (``nan`` where untested).
    smoothed : (R, H, W) float
        Smoothed values (``-inf`` where untested).
    grasps : Grasps
    """

    grids: HeightGrids
    tested: np.ndarray
    values: np.ndarray
    smoothed: np.ndarray
    grasps: Grasps


def detect(
    grids: HeightGrids,
    model: HAFModel,
    features: FeatureSet,
    gripper: GripperSpec,
    *,
    search_area: tuple[float, float],
    params: HAFDetectParams | None = None,
    method: str = "haf",
    pool: int | None = None,
    fill: bool = False,
    margin_cells: int = 0,
) -> HAFResult:
    """Run the classifier over the tested windows of all rolls and turn the best cells into grasps.

    Parameters
    ----------
    grids : HeightGrids
        Rolled height grids of the cloud.
    model : HAFModel
        Trained SVM for ``gripper``; its feature count must match ``features``.
    features : FeatureSet
        The HAF vector definition.
    gripper : GripperSpec
        Parallel gripper (its opening sets the grasp-height span and the reported width).
    search_area : (2,) float
        Search rectangle (m) of the grid parameters.
    params : HAFDetectParams, optional
    pool : int, optional
        How many grasps to keep after non-maximum suppression (default ``top_k``): a planner that
        re-ranks them by ``p_success`` asks for more than it returns.
    fill : bool
        Fill the pool with the best windows below ``min_score`` (after every window above it) when
        fewer score above: the re-ranking then has alternatives to the SVM's few picks, e.g. when
        their hands hit an obstacle.
    margin_cells : int
        The position error in cells: :func:`material_margin` is tested with twice it, else once
        (``params.margin_cells`` fixes the margin when set); candidates whose shifted hands lose
        the material are dropped when any other candidate keeps it (``info["dropped_margin"]``
        counts them, ``info["margin_cells"]`` is the margin used).

    Returns
    -------
    HAFResult
        With ``grasps`` best first.  When no window scores above ``min_score`` (the SVM is
        unsure), the best windows with material between the fingers are returned anyway, by
        smoothed SVM value, with ``info["unsure"]`` True and ``info["note"]`` saying so, as
        haf_grasping does; empty, with a reason, only when no window has material between the
        fingers.
    """
    p = params or HAFDetectParams()
    t0 = time.perf_counter()
    tested = evaluated_windows(grids, search_area, p)
    r, i, j = np.nonzero(tested)
    values = np.full(grids.shape, np.nan)
    info: dict[str, Any] = {"n_tested": int(len(r)), "n_rolls": int(grids.shape[0]), "base_height": grids.base,
                            "model": model.meta.get("name", "")}
    if not len(r):
        g = Grasps.empty("no window with height data inside the search area", method=method,
                         gripper=gripper.name, **info)
        return HAFResult(grids, tested, values, np.full(grids.shape, -np.inf), g)
    with _blas_threads(p.blas_threads):
        Xt = haf_features(grids.integral, r, i, j, features, dtype=np.float32, transposed=True)
        values[r, i, j] = model.decision_function_t(Xt)
    smoothed = smooth_values(values, tested, p)
    cells, vals, lengths = rank_cells(smoothed, p.tie_tol)
    top = top_between_fingers(grids, gripper)
    material = top[cells[:, 0], cells[:, 1], cells[:, 2]] >= p.min_top_height
    keep = (vals > p.min_score) & material
    info["unsure"] = False
    if not keep.any() and material.any():
        # the SVM is unsure: its best windows with material between the fingers, as haf_grasping does
        keep = material
        info["unsure"] = True
        info["best_value"] = float(vals[material].max())
        info["note"] = (f"no window scored above min_score={p.min_score}; the best windows with material "
                        f"between the fingers are returned")
    elif fill:  # cells are sorted by value: the windows above min_score stay first
        keep = material
    heights = grasp_heights(grids, gripper, p, top)
    n_margin = int(margin_cells if p.margin_cells is None else p.margin_cells)
    if keep.any() and n_margin > 0:
        hc = heights[cells[:, 0], cells[:, 1], cells[:, 2]]
        tiers = (n_margin,) if p.margin_cells is not None else (2 * n_margin, n_margin)
        for n in tiers:  # twice the error where the item affords it, else once
            robust = material_margin(top, hc, cells, n, p.margin_bite)
            if (keep & robust).any():
                info["dropped_margin"] = int((keep & ~robust).sum())
                info["margin_cells"] = n
                keep &= robust
                break
    cells, vals, lengths = cells[keep], vals[keep], lengths[keep]
    info["time_s"] = time.perf_counter() - t0
    if not len(cells):
        info["best_value"] = float(np.nanmax(smoothed[np.isfinite(smoothed)])) if np.isfinite(smoothed).any() else None
        g = Grasps.empty(f"no window for gripper {gripper.name!r} has material between the fingers",
                         method=method, gripper=gripper.name, **info)
        return HAFResult(grids, tested, values, smoothed, g)
    cr, ci, cj = cells.T
    h = heights[cr, ci, cj]
    pos = grids.cell_points(cr, ci, cj, h)
    # non-maximum suppression: loop over the (few) accepted grasps, vectorised over candidates
    roll_deg = np.rad2deg(grids.rolls[cr]) % 180.0
    alive = np.ones(len(cells), dtype=bool)
    chosen: list[int] = []
    n_keep = int(pool) if pool is not None else int(p.top_k)
    while len(chosen) < n_keep and alive.any():
        k = int(np.argmax(alive))
        chosen.append(k)
        d = np.linalg.norm(pos - pos[k], axis=1)
        dr = np.abs(roll_deg - roll_deg[k])
        dr = np.minimum(dr, 180.0 - dr)
        alive &= ~((d < p.nms_distance) & (dr < p.nms_roll_deg))
        alive[k] = False
    sel = np.asarray(chosen, dtype=int)
    poses = cell_poses(grids, cr[sel], ci[sel], cj[sel], h[sel])
    meta = {
        "roll": grids.rolls[cr[sel]],
        "cell": cells[sel],
        "grasp_height": h[sel],
        "svm_value": values[cr[sel], ci[sel], cj[sel]],
        "run_length": lengths[sel],
    }
    g = Grasps.from_poses(poses, vals[sel], np.full(len(sel), gripper.max_opening), method=method,
                          gripper=gripper.name, meta=meta, info=info)
    return HAFResult(grids, tested, values, smoothed, g)
