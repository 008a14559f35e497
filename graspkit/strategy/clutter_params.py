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
CLUTTER_PLANNERS = ("cna", "topdown", "haf", "agile")


@dataclass(frozen=True)
class ClutterParams:
    """Parameters of clutter mode (metres).

    Parameters
    ----------
    planners : tuple of str
        Any of ``"cna"`` and ``"topdown"`` (per surface; :mod:`graspkit.strategy.clutter_topdown`),
        ``"haf"`` and ``"agile"`` (whole cloud).  Default: all four.
    grippers : tuple of str or None
        Grippers to plan for; ``None`` = the gripper passed to the planner.  CNA plans for each;
        HAF and AGILE only for the parallel ones.
    background : str
        ``"auto"`` (default: the ``workspace`` tote when one is given, else the container found as
        the frame's floor and wall planes, else the default tote below), ``"tote"`` (the
        ``workspace`` or the default tote), ``"planes"`` (found planes only) or ``"none"``
        (see :mod:`graspkit.strategy.clutter_tote`).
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
        CNA's two-finger grasps are moved this far (m) along the approach into the material: CNA aims
        the fingertips at the surface, and under 1 cm of robot imprecision they then often stop
        above a soft item (docs/experiments.md, Evaluation).
    approach_distance : float
        Pre-grasp stand-off along the approach (m): the swept tool starts this far back.
    imprecision : (float, float)
        RMS position (m) and rotation (deg) error of the arm for ``p_success``: (0.01, 2.0).
    samples : int
        Perturbed poses per grasp for ``p_success`` (16).
    rank : str
        ``"robust"`` (default: ``p_success`` first, the clutter score breaks near-ties) or
        ``"nominal"`` (the clutter score alone; ``p_success`` is still written).
    weight_clutter : float
        Weight of the clutter score (height, planner score, source prior; about 0 to 1.2) added to
        ``p_success`` in the robust rank: 0.1, so it reorders grasps whose ``p_success`` differs by
        less than two of the 16 perturbation samples.
    max_item_radius : float
        Suction's ``p_success`` sees the points of the surface's cluster within the surface radius
        plus this (m) of its centre: the item's neighbourhood for the seal and the mass estimate.
    contact_radius : float
        A grasp's tool point must have an item point within this (m): it never aims at the floor,
        a wall or empty space.
    support_planes, support_tilt_deg, min_support_extent, floor_step, min_step_extent, min_wall_height, max_height
        The found container (:func:`graspkit.strategy.clutter_tote.find_support`): planes extracted (8),
        the tilt a floor / wall normal may have from up / level (12 deg), the smallest extent of a
        floor or wall plane (0.15 m), the height of height of floor levels about the floor plane that are still floor (2 cm), the least extent of such a level both ways (0.3 m: wider than any ARC'17 item's second side, 0.19 m), the
        least height of a wall (5 cm) and the highest item point above the floor (0.5 m).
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
    max_peaks, min_peak_points : int
        Item pieces too small to be a surface (``min_peak_points`` = 3 to ``min_surface_points``
        voxels: a glass's rim, a wire) get top-down candidates too, the ``max_peaks`` = 8 highest
        (:func:`graspkit.strategy.clutter_topdown.peak_regions`); 0 = none.
    cover_radius, cover_tolerance, cover_span, cover_weight : float
        The top of the pile first (:mod:`graspkit.strategy.clutter_pile`): a grasp whose
        neighbourhood (the item points within ``cover_radius``, 3 cm, across ``up``) rises more than
        ``cover_tolerance`` (1 cm: a tilted face's own slope, sensor noise) above it loses up to
        ``cover_weight`` (0.5) of its rank, reached ``cover_span`` (4 cm) higher: the item under or
        beside a taller one waits.
    cna_params, haf_params, agile_params : dict
        Extra keyword arguments for each planner.  HAF gets a grid over the whole tote (its
        ``search_area`` = the tote's floor); AGILE gets ``max_approach_angle_deg=45``.

    References
    ----------
    Thesis section 6.2.
    """

    planners: tuple[str, ...] = ("cna", "topdown", "haf", "agile")
    grippers: tuple[str, ...] | None = None
    background: str = "auto"
    tote_origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tote_size: tuple[float, float, float] = (0.60, 0.39, 0.33)
    tote_east: tuple[float, float, float] = (1.0, 0.0, 0.0)
    floor_margin: float = 0.006
    wall_margin: float = 0.012
    voxel_size: float = 0.005
    cluster_tolerance: float = 0.0095
    min_surface_points: int = 15
    plane_threshold: float = 0.004
    max_planes: int = 4
    cylinders: bool = True
    cylinder_threshold: float = 0.004
    max_surfaces: int = 24
    grasps_per_surface: int = 3
    whole_cloud_grasps: int = 20
    pinch_depth: float = 0.01
    approach_distance: float = 0.10
    imprecision: tuple[float, float] = (0.01, 2.0)
    samples: int = 16
    rank: str = "robust"
    weight_clutter: float = 0.1
    max_item_radius: float = 0.03
    contact_radius: float = 0.015
    support_planes: int = 8
    support_tilt_deg: float = 12.0
    min_support_extent: float = 0.15
    floor_step: float = 0.02
    min_step_extent: float = 0.3
    min_wall_height: float = 0.05
    max_height: float = 0.5
    weight_score: float = 0.4
    weight_height: float = 0.6
    source_prior: tuple[tuple[str, float], ...] = (("cna+vacuum", 0.15), ("cna+pincher", 0.0),
                                                   ("haf+pincher", 0.05), ("agile+pincher", 0.05),
                                                   ("cna+wide", 0.0), ("haf+wide", 0.05))
    avoid: tuple[tuple[tuple[float, float, float], str], ...] = ()
    avoid_radius: float = 0.03
    defer_penalty: float = 2.0
    max_peaks: int = 8
    min_peak_points: int = 3
    cover_radius: float = 0.03
    cover_tolerance: float = 0.01
    cover_span: float = 0.04
    cover_weight: float = 0.5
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
        if self.background not in ("auto", "tote", "planes", "none"):
            raise InvalidParameterError(f"ClutterParams.background must be 'auto', 'tote', 'planes' or 'none', "
                                        f"got {self.background!r}")
        if self.rank not in ("robust", "nominal"):
            raise InvalidParameterError(f"ClutterParams.rank must be 'robust' or 'nominal', got {self.rank!r}")
        from ..robust.params import check_imprecision

        check_imprecision(self.imprecision)
        object.__setattr__(self, "imprecision", tuple(float(v) for v in self.imprecision))
        for name, lo, hi in (("support_tilt_deg", 1.0, 45.0), ("min_support_extent", 0.01, 5.0),
                             ("floor_step", 0.0, 0.1), ("min_step_extent", 0.01, 5.0), ("min_wall_height", 0.0, 1.0), ("max_height", 0.01, 5.0),
                             ("weight_clutter", 0.0, 10.0), ("max_item_radius", 0.0, 0.5),
                             ("contact_radius", 0.001, 0.1), ("cover_radius", 0.0, 0.2),
                             ("cover_tolerance", 0.0, 0.2), ("cover_span", 0.001, 0.5), ("cover_weight", 0.0, 10.0)):
            v = getattr(self, name)
            if not np.isfinite(v) or not lo <= v <= hi:
                raise InvalidParameterError(f"ClutterParams.{name} must be in [{lo}, {hi}], got {v!r}")
        for name in ("tote_origin", "tote_size", "tote_east"):
            v = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise InvalidParameterError(f"ClutterParams.{name} must be a finite 3-vector, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if min(self.tote_size) <= 0:
            raise InvalidParameterError(f"ClutterParams.tote_size must be > 0 m, got {self.tote_size!r}")
        for name in ("floor_margin", "wall_margin", "pinch_depth", "approach_distance"):
            v = getattr(self, name)
            if not np.isfinite(v) or not 0 <= v <= 0.3:
                raise InvalidParameterError(f"ClutterParams.{name} must be in [0, 0.3] m, got {v!r}")
        for name in ("voxel_size", "cluster_tolerance", "plane_threshold", "cylinder_threshold"):
            v = getattr(self, name)
            if not np.isfinite(v) or not 0 < v <= 0.1:
                raise InvalidParameterError(f"ClutterParams.{name} must be in (0, 0.1] m, got {v!r}")
        for name, lo in (("min_surface_points", 3), ("max_planes", 0), ("max_surfaces", 1),
                         ("grasps_per_surface", 1), ("whole_cloud_grasps", 1), ("samples", 2),
                         ("support_planes", 1), ("max_peaks", 0), ("min_peak_points", 1)):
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
