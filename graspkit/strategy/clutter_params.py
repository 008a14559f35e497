"""Parameters of clutter mode (:class:`ClutterParams`), shared by its segmentation, clearance and
meta-planner modules."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from ..errors import InvalidParameterError
from ..grippers import get_gripper
from ..workspace import Tote

__all__ = ["ClutterParams", "CLUTTER_PLANNERS"]

#: Planners clutter mode can combine.
CLUTTER_PLANNERS = ("cna", "haf", "agile")


@dataclass(frozen=True)
class ClutterParams:
    """Parameters of clutter mode (metres).

    Parameters
    ----------
    planners : tuple of str
        Any of ``"cna"`` (per surface), ``"haf"`` and ``"agile"`` (whole cloud).
    grippers : tuple of str or None
        Grippers to plan for; ``None`` = the gripper passed to the planner.  CNA plans for each;
        HAF and AGILE only for the parallel ones.
    background : str
        ``"tote"`` (known tote box), ``"planes"`` (dominant floor/wall planes) or ``"none"``.
    tote_origin, tote_size, tote_east : (3,) float
        Inner floor centre, inner size (along east, north, up) and east direction of the tote in
        the cloud frame; the ARC'17 tote of :data:`graspkit.scene.ARC_TOTE` by default.
    floor_margin : float
        Points lower than this above the floor are background (sensor noise is ~1-2 mm at 0.6 m).
    wall_margin : float
        Points closer than this to a wall are background.
    voxel_size : float
        Voxel edge for clustering and surface extraction.
    cluster_tolerance : float
        Voxels closer than this are connected (a bit over ``voxel_size * sqrt(3)`` joins
        diagonal neighbours).
    min_surface_points : int
        Fewest voxels of a surface (a 3.5 cm cup covers ~40 voxels of 5 mm).
    plane_threshold : float
        Inlier distance of the plane extraction.
    max_planes : int
        Most planes extracted per cluster.
    cylinders : bool
        Also extract cylinders from what the planes leave.
    cylinder_threshold : float
        Inlier distance of the cylinder extraction.
    max_surfaces : int
        Most surfaces planned on, highest first.
    grasps_per_surface : int
        Best CNA grasps kept per surface and gripper.
    whole_cloud_grasps : int
        Best HAF / AGILE grasps kept.
    pinch_depth : float
        CNA's Pincher grasps are moved this far (m) along the approach into the material: CNA aims
        the fingertips at the surface, and under 1 cm of robot imprecision they then often stop
        above a soft item (docs/experiments.md, Evaluation).
    finger_sink : float
        Points less than this behind the fingertips do not block the fingers (soft material the
        fingers push into, m).
    check_clearance : bool
        Rank last the grasps whose tool would meet a tote wall or another point of the cloud on its
        way in (the swept volume of the cup and tool, or of the two fingers, over
        ``approach_distance`` plus the tool length); ``meta["clear"]`` says which.  They are kept:
        the test is conservative, and a blocked-looking grasp is better than none.
    clearance_margin : float
        Extra radius of the swept volume (m).
    approach_distance : float
        Pre-grasp stand-off along the approach (m), as in the robot and outcome models.
    weight_score, weight_height : float
        Weights of the normalised planner score and of the relative height in the clutter score.
    source_prior : tuple of (str, float)
        Added to the clutter score per source label (``"cna+vacuum"``...).
    avoid : tuple of ((3,) float, str)
        Spots where a gripper failed before (the robot's memory): CNA skips that gripper on every
        surface within ``avoid_radius`` of such a spot, and whole-cloud planners drop that
        gripper's grasps within ``6 * avoid_radius`` of it.
    avoid_radius : float
        How close a failed spot must be to a surface's points to rule the surface out (m).
    defer_penalty : float
        Subtracted from the clutter score of the other grippers' grasps on such a surface: they
        are tried after every other item (the second priority without risking two failures in a
        row on an item neither gripper can lift).
    cna_params, haf_params, agile_params : dict
        Extra keyword arguments for each planner.  HAF gets a grid over the whole tote (its
        ``search_area`` = the tote's floor); AGILE gets ``max_approach_angle_deg=45``.

    References
    ----------
    Thesis section 6.2.
    """

    planners: tuple[str, ...] = ("cna",)
    grippers: tuple[str, ...] | None = None
    background: str = "tote"
    tote_origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tote_size: tuple[float, float, float] = (0.60, 0.39, 0.33)
    tote_east: tuple[float, float, float] = (1.0, 0.0, 0.0)
    floor_margin: float = 0.006
    wall_margin: float = 0.012
    voxel_size: float = 0.005
    cluster_tolerance: float = 0.0095
    min_surface_points: int = 30
    plane_threshold: float = 0.004
    max_planes: int = 4
    cylinders: bool = True
    cylinder_threshold: float = 0.004
    max_surfaces: int = 24
    grasps_per_surface: int = 3
    whole_cloud_grasps: int = 20
    pinch_depth: float = 0.01
    finger_sink: float = 0.02
    check_clearance: bool = True
    clearance_margin: float = 0.003
    approach_distance: float = 0.10
    weight_score: float = 0.4
    weight_height: float = 0.6
    source_prior: tuple[tuple[str, float], ...] = (("cna+vacuum", 0.15), ("cna+pincher", 0.0),
                                                   ("haf+pincher", 0.05), ("agile+pincher", 0.05))
    avoid: tuple[tuple[tuple[float, float, float], str], ...] = ()
    avoid_radius: float = 0.01
    defer_penalty: float = 2.0
    cna_params: Mapping[str, Any] = field(default_factory=dict)
    haf_params: Mapping[str, Any] = field(default_factory=dict)
    agile_params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        planners = tuple(str(p).lower() for p in np.atleast_1d(np.asarray(self.planners, dtype=object)))
        bad = [p for p in planners if p not in CLUTTER_PLANNERS]
        if not planners or bad:
            raise InvalidParameterError(f"ClutterParams.planners must be a non-empty subset of {CLUTTER_PLANNERS}, "
                                        f"got {self.planners!r}")
        object.__setattr__(self, "planners", planners)
        if self.grippers is not None:
            grippers = tuple(str(g) for g in np.atleast_1d(np.asarray(self.grippers, dtype=object)))
            if not grippers:
                raise InvalidParameterError("ClutterParams.grippers must name at least one gripper or be None")
            for g in grippers:
                get_gripper(g)
            object.__setattr__(self, "grippers", grippers)
        if self.background not in ("tote", "planes", "none"):
            raise InvalidParameterError(f"ClutterParams.background must be 'tote', 'planes' or 'none', "
                                        f"got {self.background!r}")
        for name in ("tote_origin", "tote_size", "tote_east"):
            v = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise InvalidParameterError(f"ClutterParams.{name} must be a finite 3-vector, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if min(self.tote_size) <= 0:
            raise InvalidParameterError(f"ClutterParams.tote_size must be > 0 m, got {self.tote_size!r}")
        for name in ("floor_margin", "wall_margin", "pinch_depth", "finger_sink", "clearance_margin",
                     "approach_distance"):
            v = getattr(self, name)
            if not np.isfinite(v) or not 0 <= v <= 0.3:
                raise InvalidParameterError(f"ClutterParams.{name} must be in [0, 0.3] m, got {v!r}")
        for name in ("voxel_size", "cluster_tolerance", "plane_threshold", "cylinder_threshold"):
            v = getattr(self, name)
            if not np.isfinite(v) or not 0 < v <= 0.1:
                raise InvalidParameterError(f"ClutterParams.{name} must be in (0, 0.1] m, got {v!r}")
        for name, lo in (("min_surface_points", 3), ("max_planes", 0), ("max_surfaces", 1),
                         ("grasps_per_surface", 1), ("whole_cloud_grasps", 1)):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < lo:
                raise InvalidParameterError(f"ClutterParams.{name} must be an int >= {lo}, got {v!r}")
        for name in ("weight_score", "weight_height"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidParameterError(f"ClutterParams.{name} must be finite and >= 0, got {v!r}")
        try:
            avoid = tuple((tuple(float(x) for x in np.asarray(pos, dtype=np.float64).reshape(3)), str(g))
                          for pos, g in self.avoid)
        except (TypeError, ValueError):
            raise InvalidParameterError("ClutterParams.avoid must be pairs ((x, y, z), gripper name), "
                                        f"got {self.avoid!r}") from None
        object.__setattr__(self, "avoid", avoid)
        if not np.isfinite(self.avoid_radius) or self.avoid_radius < 0:
            raise InvalidParameterError(f"ClutterParams.avoid_radius must be >= 0 m, got {self.avoid_radius!r}")
        object.__setattr__(self, "source_prior", tuple((str(k), float(v)) for k, v in dict(self.source_prior).items()))

    @property
    def tote(self) -> Tote:
        """The tote given by ``tote_origin``, ``tote_size`` and ``tote_east`` (:class:`graspkit.workspace.Tote`)."""
        return Tote(inner_size=self.tote_size, origin=self.tote_origin, east=self.tote_east)

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> "ClutterParams":
        """Build from keyword arguments; unknown names raise :class:`InvalidParameterError`."""
        names = {f.name for f in fields(cls)}
        bad = sorted(set(kwargs) - names)
        if bad:
            raise InvalidParameterError(f"unknown clutter parameter(s) {bad}; valid: {sorted(names)}")
        return cls(**kwargs)
