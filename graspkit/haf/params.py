"""Parameters of the HAF stages, one frozen dataclass per stage, with haf_grasping's defaults.

Lengths are metres, angles in names ending ``_deg`` are degrees.  Grid sizes are counted in
cells (1 cell = ``cell_size`` metres, 1 cm by default).

References
----------
Thesis section 3.1.1; Fischinger, Weiss and Vincze, "Learning grasps with topographic
features", IJRR 2015 (the haf_grasping defaults: 56 x 56 grid, 14 x 14 windows, 15 deg rolls).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import route_params
from ..errors import InvalidParameterError

__all__ = ["HAFGridParams", "HAFDetectParams", "split_params", "roll_angles", "grid_for_area"]


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise InvalidParameterError(msg)


@dataclass(frozen=True)
class HAFGridParams:
    """Height grid of the cloud seen along the approach direction (thesis Fig. 3.1).

    Parameters
    ----------
    grid_shape : (2,) int
        Cells along the closing axis (rows) and the jaw axis (columns); 56 x 56 as haf_grasping.
    cell_size : float
        Edge of one square cell (m); 1 cm in the thesis.
    roll_step_deg, roll_max_deg : float
        Gripper rolls about the approach tested: ``0, step, 2 step, ... < roll_max_deg``.
        15 deg steps up to 190 deg give the 13 rolls 0-180 deg.
    approach : (3,) float or None
        Approach direction (gripper into the scene); ``None`` means straight down, ``-up``.
    search_center : (3,) float or None
        Centre of the grid and of the search rectangle; ``None`` means the centroid of the
        points.  Only its position across the approach matters.
    search_area : (2,) float
        Size (m) of the rectangle where the hand may go, along the base closing axis and the
        base jaw axis (haf_grasping: 32 x 44 cells).  It is fixed in the cloud frame, so it is
        a rotated rectangle in every rolled grid.
    base_height : float or None
        Height (m, along ``-approach``) of the support plane, which becomes height 0.  ``None``:
        the plane through the cloud frame's origin (a robot or table frame, table at z = 0, as
        haf_grasping expects), lowered to the lowest point when points lie below it (camera
        frames), so that every height is >= 0.  Cells without data are 0.
    """

    grid_shape: tuple[int, int] = (56, 56)
    cell_size: float = 0.01
    roll_step_deg: float = 15.0
    roll_max_deg: float = 190.0
    approach: tuple[float, float, float] | None = None
    search_center: tuple[float, float, float] | None = None
    search_area: tuple[float, float] = (0.32, 0.44)
    base_height: float | None = None

    def __post_init__(self) -> None:
        shape = tuple(int(s) for s in np.asarray(self.grid_shape).reshape(-1))
        _check(len(shape) == 2 and min(shape) >= 16 and max(shape) <= 1024,
               f"grid_shape must be two cell counts in [16, 1024], got {self.grid_shape!r}")
        object.__setattr__(self, "grid_shape", shape)
        _check(np.isfinite(self.cell_size) and 0.001 <= self.cell_size <= 0.1,
               f"cell_size must be in [0.001, 0.1] m, got {self.cell_size}")
        _check(0 < self.roll_step_deg <= 360, f"roll_step_deg must be in (0, 360], got {self.roll_step_deg}")
        _check(0 < self.roll_max_deg <= 360, f"roll_max_deg must be in (0, 360], got {self.roll_max_deg}")
        area = tuple(float(a) for a in np.asarray(self.search_area, dtype=float).reshape(-1))
        _check(len(area) == 2 and all(np.isfinite(a) and a > 0 for a in area),
               f"search_area must be two positive lengths in m, got {self.search_area!r}")
        object.__setattr__(self, "search_area", area)
        for name in ("approach", "search_center"):
            v = getattr(self, name)
            if v is not None:
                arr = np.asarray(v, dtype=float).reshape(-1)
                _check(arr.shape == (3,) and np.isfinite(arr).all(), f"{name} must be a finite 3-vector, got {v!r}")
                if name == "approach":
                    _check(np.linalg.norm(arr) > 1e-9, "approach must be non-zero")
                object.__setattr__(self, name, tuple(arr.tolist()))
        if self.base_height is not None:
            _check(np.isfinite(self.base_height), f"base_height must be finite, got {self.base_height}")

    @property
    def n_rolls(self) -> int:
        """Number of tested rolls (13 by default)."""
        return len(roll_angles(self))


def roll_angles(params: HAFGridParams) -> np.ndarray:
    """``(R,)`` roll angles (rad): ``0, step, ...`` strictly below ``roll_max_deg``."""
    n = int(np.ceil(params.roll_max_deg / params.roll_step_deg - 1e-9))
    return np.deg2rad(params.roll_step_deg * np.arange(max(n, 1)))


@dataclass(frozen=True)
class HAFDetectParams:
    """Which windows are tested, how the SVM values are smoothed, and how grasps are made.

    Parameters
    ----------
    window : int
        Edge of the feature window in cells (14).
    search_margin : float
        Grasp centres keep this distance (m) inside the search rectangle (haf: 7 cells, the
        hand would touch the box wall otherwise).
    occupancy_cells : int
        Edge of the neighbourhood that must hold data for a window to be evaluated (8).
    occupancy_min : float
        Least sum of heights (m x cells) in that neighbourhood (haf_grasping: 0.03).
    unevaluated_value : float
        SVM value given to windows that are not evaluated, inside the smoothing.
    min_score : float
        Smoothed SVM decision values at or below this are no grasp (0 = the SVM boundary).
    top_k : int
        Most grasps returned.
    nms_distance : float
        A grasp suppresses lower-scored ones whose centres are closer than this (m) ...
    nms_roll_deg : float
        ... and whose roll differs by less than this (deg, modulo 180).
    grasp_depth : float
        The fingertips go this far (m) below the highest point between the fingers (haf: 2 cm) ...
    max_depth_fraction : float
        ... but at most this fraction of that point's height above the support: on an item lower
        than ``grasp_depth / max_depth_fraction`` (4 cm) the tips stop half-way down, so that a
        vertical error of the arm moves them within the material, neither above it nor onto the
        support (1 keeps haf_grasping's rule).
    floor_clearance : float
        ... but stay at least this high (m) above the support plane.
    min_top_height : float
        A grasp needs something at least this high (m) above the support plane between its open
        fingers (no grasps closing on empty cells, whatever the SVM says).
    margin_cells : int or None
        Robustness margin (cells) against the arm's position error: a window is kept only if the
        material between the open fingers still reaches ``margin_bite`` above the fingertips when
        the hand is shifted by up to this many cells along both grid axes (when any window passes;
        otherwise none is dropped).  None: twice ``ceil(position error / cell_size)`` of the
        planner's ``imprecision`` where some window passes, else once (2, else 1 cell for 1 cm);
        0 turns the test off.
    margin_bite : float
        Height (m) of material above the fingertips the shifted hands still need (5 mm: the pads
        close on material, not on its top edge).
    tie_tol : float
        Smoothed values closer than this count as equal (the longest-run tie rule).
    blas_threads : int or None
        BLAS threads for HAF's matrix products (features and SVM).  1 (default): these products
        are small, gain little from more threads, and threads that wait for each other on a
        shared machine double the wall time.  ``None`` keeps the process-wide setting.
    """

    window: int = 14
    search_margin: float = 0.07
    occupancy_cells: int = 8
    occupancy_min: float = 0.03
    unevaluated_value: float = -1.0
    min_score: float = 0.0
    top_k: int = 10
    nms_distance: float = 0.02
    nms_roll_deg: float = 30.0
    grasp_depth: float = 0.02
    max_depth_fraction: float = 0.5
    floor_clearance: float = 0.005
    min_top_height: float = 0.01
    margin_cells: int | None = None
    margin_bite: float = 0.005
    tie_tol: float = 1e-9
    blas_threads: int | None = 1

    def __post_init__(self) -> None:
        _check(self.window == 14, f"window must be 14 cells (the feature set is defined on 14 x 14), got {self.window}")
        _check(0 <= self.search_margin <= 1.0, f"search_margin must be in [0, 1] m, got {self.search_margin}")
        _check(2 <= int(self.occupancy_cells) <= 14 and int(self.occupancy_cells) % 2 == 0,
               f"occupancy_cells must be an even count in [2, 14], got {self.occupancy_cells}")
        _check(self.occupancy_min >= 0, f"occupancy_min must be >= 0, got {self.occupancy_min}")
        _check(np.isfinite(self.unevaluated_value), "unevaluated_value must be finite")
        _check(np.isfinite(self.min_score), "min_score must be finite")
        _check(1 <= int(self.top_k) <= 10000, f"top_k must be in [1, 10000], got {self.top_k}")
        _check(self.nms_distance >= 0, f"nms_distance must be >= 0 m, got {self.nms_distance}")
        _check(0 <= self.nms_roll_deg <= 180, f"nms_roll_deg must be in [0, 180], got {self.nms_roll_deg}")
        _check(0 <= self.grasp_depth <= 0.2, f"grasp_depth must be in [0, 0.2] m, got {self.grasp_depth}")
        _check(0 < self.max_depth_fraction <= 1,
               f"max_depth_fraction must be in (0, 1], got {self.max_depth_fraction}")
        _check(self.margin_cells is None or (isinstance(self.margin_cells, (int, np.integer))
                                             and not isinstance(self.margin_cells, bool) and 0 <= self.margin_cells <= 5),
               f"margin_cells must be None or an integer in [0, 5], got {self.margin_cells!r}")
        _check(np.isfinite(self.margin_bite) and 0 <= self.margin_bite <= 0.1,
               f"margin_bite must be in [0, 0.1] m, got {self.margin_bite}")
        _check(0 <= self.floor_clearance <= 0.1, f"floor_clearance must be in [0, 0.1] m, got {self.floor_clearance}")
        _check(0 <= self.min_top_height <= 1.0, f"min_top_height must be in [0, 1] m, got {self.min_top_height}")
        _check(self.tie_tol >= 0, f"tie_tol must be >= 0, got {self.tie_tol}")
        _check(self.blas_threads is None or int(self.blas_threads) >= 1,
               f"blas_threads must be None or >= 1, got {self.blas_threads}")


def split_params(params: dict[str, Any]) -> tuple[HAFGridParams, HAFDetectParams, dict[str, Any]]:
    """Split flat keyword parameters into the stage dataclasses (:func:`graspkit._validate.route_params`).

    Accepts ready-made ``grid=HAFGridParams(...)`` / ``detect=HAFDetectParams(...)`` too; flat
    fields are applied on top of them.  ``model`` and ``features`` are passed through in the
    third item.

    Raises
    ------
    InvalidParameterError
        For a name neither stage knows, naming the valid ones.
    """
    stages, rest = route_params(params, {"grid": HAFGridParams, "detect": HAFDetectParams}, owner="HAF",
                                extra=("model", "features"))
    return stages["grid"], stages["detect"], rest


def grid_for_area(center: Any, area: Any, *, cell_size: float = 0.01, border_cells: int = 16) -> dict[str, Any]:
    """HAF grid keywords that cover a whole search rectangle (e.g. a tote floor) at every roll.

    Parameters
    ----------
    center : (3,) float
        Centre of the rectangle in the cloud frame (m).
    area : (2,) float
        Its size along the closing and the jaw axis of roll 0 (m), > 0.
    cell_size : float
        Edge of one cell (m); HAF's default 1 cm.
    border_cells : int
        Extra cells around the longest side, so the windows at the rectangle's border fit.

    Returns
    -------
    dict
        ``grid_shape`` (square, ``ceil(max(area) / cell_size) + border_cells`` cells a side),
        ``cell_size``, ``search_center`` and ``search_area``: keywords of :func:`graspkit.haf.plan_haf`.
    """
    sx, sy = (float(a) for a in np.asarray(area, dtype=float).reshape(2))
    _check(sx > 0 and sy > 0 and np.isfinite(sx) and np.isfinite(sy),
           f"area must be two positive lengths in m, got {area!r}")
    n = int(np.ceil(max(sx, sy) / cell_size)) + int(border_cells)
    return {"grid_shape": (n, n), "cell_size": float(cell_size), "search_center": tuple(center),
            "search_area": (sx, sy)}
