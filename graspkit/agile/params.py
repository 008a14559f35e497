"""Parameters of the AGILE stages, one frozen dataclass per stage (gpd's split).

Defaults follow the public agile_grasp / gpd values where they exist (2000 samples, 1 cm initial
bite, friction cone, at least 6 points per finger side, 3 inliers per handle), and the thesis's
hand description (Fig. 3.5a) otherwise.  Lengths are metres.

References
----------
Thesis section 3.1.2 (AGILE), Fig. 3.5 (hand geometry, cutting plane); ten Pas and Platt,
"Using geometry to detect grasp poses in 3D point clouds", ISRR 2015.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .._validate import check_int, check_positive, route_params
from ..errors import InvalidParameterError

__all__ = ["FrameParams", "CandidateParams", "AntipodalParams", "DescriptorParams", "HandleParams",
           "DetectParams", "split_params"]


def _positive(obj: Any, *names: str) -> None:
    for n in names:
        check_positive(f"{type(obj).__name__}.{n}", getattr(obj, n))


def _int_at_least(obj: Any, name: str, lo: int) -> None:
    check_int(f"{type(obj).__name__}.{name}", getattr(obj, name), lo)


@dataclass(frozen=True)
class FrameParams:
    """Local reference frames by a Taubin quadric fit (:mod:`graspkit.agile.frames`).

    Parameters
    ----------
    radius : float
        Neighbourhood radius of the quadric fit around each sample (m); agile_grasp uses 1-3 cm.
    max_neighbours : int
        At most this many nearest neighbours inside ``radius`` enter the fit (>= 10).
    min_neighbours : int
        Samples with fewer neighbours get no frame (>= 9, the quadric has 9 degrees of freedom).
    """

    radius: float = 0.015
    max_neighbours: int = 48
    min_neighbours: int = 12

    def __post_init__(self) -> None:
        _positive(self, "radius")
        _int_at_least(self, "max_neighbours", 10)
        _int_at_least(self, "min_neighbours", 9)
        if self.min_neighbours > self.max_neighbours:
            raise InvalidParameterError(
                f"min_neighbours ({self.min_neighbours}) must not exceed max_neighbours ({self.max_neighbours})")


@dataclass(frozen=True)
class CandidateParams:
    """Hand search around each local frame (:mod:`graspkit.agile.candidates`).

    Parameters
    ----------
    num_orientations : int
        Hand orientations about the curvature axis, evenly spread over [-90, 90) degrees from
        the (negated) normal (agile_grasp: 8).
    num_placements : int
        Finger placements along the closing direction, the sample staying between the fingers.
    init_bite : float
        Fingertip depth beyond the sample point along the approach before deepening (m, 1 cm).
    max_collision_length : float
        Fingers longer than this are collision-checked over this length behind the fingertips
        only (m); the Pincher's 35 cm fingers are checked over 6 cm.
    max_depth : float or None
        Deepest fingertip position beyond the sample along the approach (m); None = the
        gripper's opening plus ``init_bite`` (an object that fits between the fingers needs no
        deeper bite), at most the checked finger length.
    base_depth : float
        Thickness of the hand base (palm) behind the fingers (m).
    hand_height : float or None
        Extent of fingers and base along the curvature axis (m); None = the gripper's
        ``finger_depth``.
    depth_step : float
        Step of the deepening search along the approach (m).
    bin_size : float
        Cell of the occupancy grid in the closing plane (m).
    min_closing_points : int
        Fewest cloud points in the closing region of a kept hand.
    """

    num_orientations: int = 8
    num_placements: int = 7
    init_bite: float = 0.01
    max_collision_length: float = 0.06
    max_depth: float | None = None
    base_depth: float = 0.01
    hand_height: float | None = None
    depth_step: float = 0.004
    bin_size: float = 0.004
    min_closing_points: int = 3

    def __post_init__(self) -> None:
        _int_at_least(self, "num_orientations", 1)
        _int_at_least(self, "num_placements", 1)
        _int_at_least(self, "min_closing_points", 1)
        _positive(self, "init_bite", "max_collision_length", "base_depth", "depth_step", "bin_size")
        if self.max_depth is not None:
            _positive(self, "max_depth")
        if self.hand_height is not None:
            _positive(self, "hand_height")


@dataclass(frozen=True)
class AntipodalParams:
    """Friction-cone labels of hands (:mod:`graspkit.agile.antipodal`).

    Parameters
    ----------
    friction_cone_deg : float
        Half angle of the friction cone (degrees, in (0, 90)).
    min_viable : int
        Points with a normal inside the cone needed on each finger side (agile_grasp: 6).
    """

    friction_cone_deg: float = 20.0
    min_viable: int = 6

    def __post_init__(self) -> None:
        if not 0 < self.friction_cone_deg < 90:
            raise InvalidParameterError(f"friction_cone_deg must be in (0, 90), got {self.friction_cone_deg!r}")
        _int_at_least(self, "min_viable", 1)


@dataclass(frozen=True)
class DescriptorParams:
    """Grasp image and HOG descriptor (:mod:`graspkit.agile.descriptors`).

    Parameters
    ----------
    image_size : int
        Side of the square grasp image in pixels.
    cell_size : int
        HOG cell side in pixels (divides ``image_size``).
    block_size : int
        HOG block side in cells (blocks overlap by all but one cell).
    orientations : int
        Unsigned gradient orientation bins.
    """

    image_size: int = 16
    cell_size: int = 4
    block_size: int = 2
    orientations: int = 9

    def __post_init__(self) -> None:
        _int_at_least(self, "image_size", 4)
        _int_at_least(self, "cell_size", 2)
        _int_at_least(self, "block_size", 1)
        _int_at_least(self, "orientations", 2)
        if self.image_size % self.cell_size:
            raise InvalidParameterError(
                f"cell_size ({self.cell_size}) must divide image_size ({self.image_size})")
        if self.block_size > self.image_size // self.cell_size:
            raise InvalidParameterError(
                f"block_size ({self.block_size}) exceeds the {self.image_size // self.cell_size} cells per side")


@dataclass(frozen=True)
class HandleParams:
    """Handle search: clusters of aligned hands (:mod:`graspkit.agile.handles`).

    Parameters
    ----------
    min_inliers : int
        Fewest hands in a handle (agile_grasp: 3).
    max_axis_angle_deg : float
        Largest angle between the curvature axes of two hands of one handle (degrees).
    max_approach_angle_deg : float
        Largest angle between their approach directions (degrees).
    max_axis_distance : float
        Largest distance of a hand's centre from the handle's axis line (m).
    max_length : float
        Largest distance along the axis between two hands of one handle (m).
    """

    min_inliers: int = 3
    max_axis_angle_deg: float = 15.0
    max_approach_angle_deg: float = 30.0
    max_axis_distance: float = 0.006
    max_length: float = 0.05

    def __post_init__(self) -> None:
        _int_at_least(self, "min_inliers", 1)
        _positive(self, "max_axis_angle_deg", "max_approach_angle_deg", "max_axis_distance", "max_length")


@dataclass(frozen=True)
class DetectParams:
    """The detector that chains the stages (:mod:`graspkit.agile.detect`).

    Parameters
    ----------
    num_samples : int
        Points sampled from the cloud as hand centres (agile_grasp: 2000).
    sample_spacing : float or None
        Samples are drawn among one point per cube of this side (m), so that no two samples lie
        in one cube: on a small item seen densely (a can whose every point is within reach of
        every hand) 2000 samples would search nearly the same hands several times over.
        None: among all points (agile_grasp's sampling).
    voxel_size : float or None
        The cloud is voxel-filtered at this leaf size first (m; gpd: 3 mm); None keeps it.
        Samples, frames and normals come from this cloud.
    hand_voxel_size : float or None
        The hand search (collisions, closing regions) runs on the cloud voxel-filtered at this
        coarser leaf size (m), with the normals averaged per voxel; None: the same cloud.
    normals_k : int
        Nearest neighbours of the PCA normals used by the antipodal test and the descriptor.
    viewpoint : (3,) float, "auto" or None
        Normals face this point (the camera).  ``"auto"``: the origin for an organized
        (camera-frame) cloud, else outward from the cloud's centroid with near-horizontal
        surfaces facing ``up``.
    min_score : float
        Hands whose SVM value is below this are dropped.
    antipodal_filter : {"none", "half", "full"}
        Also require this antipodal class of the hands kept.  Default ``"half"``: at least one
        finger side must meet the friction cone on the observed normals, which rejects hands
        pinching an edge or a corner whatever the SVM says; ``"none"``: the SVM alone decides,
        as in agile_grasp.
    workspace : ((3,), (3,)) float or None
        Keep hands whose centre lies in this box (lower, upper corners, m).
    max_approach_angle_deg : float or None
        Keep hands whose approach is within this angle of ``-up`` (degrees).  Default 90: no
        approach from below the horizontal, which would come through the support (the table or the
        tote floor) the item rests on.  ``None`` keeps every direction (agile_grasp's behaviour; use
        it for a cloud without a support, or pass the true ``up`` of a camera-framed cloud).
    max_grasps : int
        At most this many grasps are returned.
    dedupe_distance : float or None
        Of hands whose centres share a cube of this side (m) and whose approach and axis agree
        to about 15 degrees, only the best ranked is returned (neighbouring samples find nearly
        the same hand); None returns them all.
    approach_sampling : {"both", "surface", "top"}
        Where the hands' approaches come from.  ``"surface"``: the thesis's AGILE, approaches in
        the plane orthogonal to each local frame's curvature axis (mostly along the surface
        normal).  ``"top"``: approaches along ``-up`` (tilted by ``top_tilt_deg`` in the closing
        plane), closing across the item's local minor horizontal extent
        (:mod:`graspkit.agile.topdown`): a pick from a tote, where tilted 35 cm fingers hit the
        walls.  ``"both"`` (default): the union, ranked together.
    top_spacing : float
        The top-down hands start at the highest sample of each horizontal cell of this side (m),
        in at most ``num_samples // 8`` cells (drawn with ``rng`` when there are more).
    top_yaws : int
        Closing directions per top-down sample, ``180 / top_yaws`` degrees apart, the first
        across the local minor extent (default 2: across and along it).
    top_tilt_deg : float
        Also try top-down approaches tilted by this angle both ways in the closing plane
        (degrees, in [0, 90); 0: straight down only).
    pinch_fallback : bool
        With ``obstacles`` given (a pick from a tote): when no hand is left (none found, or every
        one's swept tool hits the obstacles), or the best one comes more than ``pinch_tilt_deg``
        off ``-up`` with a ``p_success`` below ``pinch_below``, try top-down pinches into the item
        (:mod:`graspkit.agile.pinch`, the thesis's practice on cloth, gloves and bags), ranked by
        the soft pinch model, and return them when the best pinch's ``p_success`` beats the best
        hand's; ``info["fallback"]`` says so.  False: the hands alone.
    pinch_below : float
        See ``pinch_fallback`` (in [0, 1]).
    pinch_tilt_deg : float
        See ``pinch_fallback`` (degrees, in [0, 180]).
    """

    num_samples: int = 2000
    sample_spacing: float | None = 0.008
    voxel_size: float | None = 0.003
    hand_voxel_size: float | None = 0.005
    normals_k: int = 12
    viewpoint: Any = "auto"
    min_score: float = 0.0
    antipodal_filter: str = "half"
    workspace: Any = None
    max_approach_angle_deg: float | None = 90.0
    max_grasps: int = 200
    dedupe_distance: float | None = 0.005
    approach_sampling: str = "both"
    top_spacing: float = 0.01
    top_yaws: int = 2
    top_tilt_deg: float = 0.0
    pinch_fallback: bool = True
    pinch_below: float = 0.5
    pinch_tilt_deg: float = 60.0

    def __post_init__(self) -> None:
        _int_at_least(self, "num_samples", 1)
        _int_at_least(self, "normals_k", 3)
        _int_at_least(self, "max_grasps", 1)
        if self.voxel_size is not None:
            _positive(self, "voxel_size")
        if self.sample_spacing is not None:
            _positive(self, "sample_spacing")
        if self.hand_voxel_size is not None:
            _positive(self, "hand_voxel_size")
        if self.approach_sampling not in ("both", "surface", "top"):
            raise InvalidParameterError(
                f"approach_sampling must be 'both', 'surface' or 'top', got {self.approach_sampling!r}")
        _positive(self, "top_spacing")
        if self.dedupe_distance is not None:
            _positive(self, "dedupe_distance")
        _int_at_least(self, "top_yaws", 1)
        if not 0 <= self.pinch_below <= 1:
            raise InvalidParameterError(f"pinch_below must be in [0, 1], got {self.pinch_below!r}")
        if not 0 <= self.pinch_tilt_deg <= 180:
            raise InvalidParameterError(f"pinch_tilt_deg must be in [0, 180], got {self.pinch_tilt_deg!r}")
        if not 0 <= self.top_tilt_deg < 90:
            raise InvalidParameterError(f"top_tilt_deg must be in [0, 90), got {self.top_tilt_deg!r}")
        if self.antipodal_filter not in ("none", "half", "full"):
            raise InvalidParameterError(
                f"antipodal_filter must be 'none', 'half' or 'full', got {self.antipodal_filter!r}")
        if self.max_approach_angle_deg is not None and not 0 < self.max_approach_angle_deg <= 180:
            raise InvalidParameterError(
                f"max_approach_angle_deg must be in (0, 180], got {self.max_approach_angle_deg!r}")


_STAGES = (FrameParams, CandidateParams, AntipodalParams, DescriptorParams, HandleParams, DetectParams)


_STAGE_KEYS = ("frames", "candidates", "antipodal", "descriptor", "handles", "detect")


def split_params(params: dict[str, Any]) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """Distribute keyword parameters over the stage dataclasses (:func:`graspkit._validate.route_params`).

    A name that two stages share (``max_approach_angle_deg``) goes to the user-facing
    detection stage; use ``handles=HandleParams(...)`` to set the handle one.  A flat field given
    with its stage object (``frames=FrameParams(), radius=0.05``) is applied on top of that object.

    Returns
    -------
    stages : tuple
        ``(FrameParams, CandidateParams, AntipodalParams, DescriptorParams, HandleParams,
        DetectParams)``.
    rest : dict
        Always empty (kept for the old signature).

    Raises
    ------
    InvalidParameterError
        For a name no stage knows, naming the valid ones.
    """
    stages, rest = route_params(params, dict(zip(_STAGE_KEYS, _STAGES)), owner="AGILE",
                                owners={"max_approach_angle_deg": "detect"})
    return tuple(stages[k] for k in _STAGE_KEYS), rest
