"""Parameters of the Centroid Normals Approach, one frozen dataclass per stage.

:class:`CNAParams` bundles the stages.  Every field of every stage can also be given by name to
:func:`graspkit.cna.plan_cna` (``plan_grasps(cloud, "cna", shape="cylinder", leaf_size=0.004)``);
:meth:`CNAParams.from_kwargs` routes each name to its stage.  Lengths are metres, angles are
degrees only in names ending ``_deg``.

The thesis prints only the scoring weights (Eq. 3.14: 0.7, 0.7, 0.3), the cup size (Table 3.2),
the basis-frame angles of stow mode (45 degrees from a wall, +-30 degree options) and the choice of
PROSAC; every other default is a judgement, stated in its docstring.

References
----------
Thesis section 3.1.3 (Figures 3.7-3.9, Eqs. 3.7-3.14), Table 3.2, section 5.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

import numpy as np

from .._validate import check_in_range, check_positive, route_params
from ..errors import InvalidParameterError
from ..workspace import Tote

__all__ = [
    "DownsampleParams",
    "ShapeParams",
    "CentroidParams",
    "RollParams",
    "PickParams",
    "StowParams",
    "ToteGeometry",
    "VacuumParams",
    "PincherParams",
    "ScoringParams",
    "CNAParams",
    "ARC2017_TOTE",
    "WALL_NAMES",
]

#: Labels of the stow classes, index = code stored in ``Grasps.meta["wall"]`` (thesis Fig. 3.8).
WALL_NAMES = ("planar", "south", "north", "east", "west")


def _positive(owner: str, name: str, value: float, *, allow_zero: bool = False, unit: str = "m") -> None:
    check_positive(f"{owner}.{name}", value, unit, allow_zero=allow_zero)


def _in_range(owner: str, name: str, value: float, lo: float, hi: float, unit: str = "") -> None:
    check_in_range(f"{owner}.{name}", value, lo, hi, unit)


def _vec3(owner: str, name: str, value: Any, *, unit_norm: bool = False) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{owner}.{name} must be a 3-vector, got {value!r}") from None
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InvalidParameterError(f"{owner}.{name} must be a finite 3-vector, got {value!r}")
    if unit_norm:
        n = float(np.linalg.norm(arr))
        if n < 1e-9:
            raise InvalidParameterError(f"{owner}.{name} must be non-zero, got {value!r}")
        arr = arr / n
    return (float(arr[0]), float(arr[1]), float(arr[2]))


# -- stage 1 -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DownsampleParams:
    """Voxel-grid downsampling, each voxel replaced by its centroid (thesis CNA step 1).

    Parameters
    ----------
    leaf_size : float
        Voxel edge (m).  ``0`` skips the stage (every point is kept).  Default 5 mm: the
        thesis does not print its leaf; 5 mm keeps ~38 samples under a 3.5 cm cup, enough for
        the cup-patch plane fit, and bounds the work on a dense Kinect segment.
    """

    leaf_size: float = 0.005

    def __post_init__(self) -> None:
        _positive("DownsampleParams", "leaf_size", self.leaf_size, allow_zero=True)


# -- stage 2 -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ShapeParams:
    """Extraction of the most prominent plane or cylinder by sample consensus (CNA step 2).

    Parameters
    ----------
    shape : {"auto", "plane", "cylinder"}
        The model to extract.  ``"auto"`` fits both and keeps the cylinder only when its support
        beats the plane's by ``auto_margin`` (see :func:`graspkit.cna.pipeline.extract_shape`).
    sac_method : str
        Sample-consensus estimator of :func:`graspkit.cloud.sac.fit`; PROSAC as in the thesis.
    threshold : float
        Inlier distance (m).  5 mm: about the depth noise of a Kinect at 1 m plus the voxel.
    max_iterations : int
        Upper bound on hypotheses (adaptive termination usually stops far earlier).
    confidence : float
        Probability of drawing one all-inlier sample, for adaptive termination.
    max_planes : int
        Planes extracted in turn, largest first.  Pick mode stops at the first that faces ``up``
        within ``max_tilt_deg``; stow mode keeps the one with most inliers x cos(tilt).
    min_inliers : int
        A shape with fewer inliers (after the connectivity filter) is not used.
    cluster_tolerance : float
        Inliers are split into connected pieces with this neighbour distance (m), and the largest
        piece is kept, so a coplanar neighbour leaking into the segment is not averaged in.
        ``0`` disables the filter.
    cylinder_radius_range : (float, float)
        Radii (m) a cylinder may take; ARC'17 cylinders are 1-6 cm.
    normal_weight : float
        Weight of the normal-angle term (radians) in the cylinder's hypothesis residual (PCL's
        normal distance weight).  0.02 lets a PCA normal be ~14 degrees off at a 5 mm threshold.
    auto_margin : float
        In ``"auto"``, the cylinder wins only when its MSAC cost times ``(1 + auto_margin)`` is
        below the plane's (a plane is the simpler model and the better suction surface).
    planar_rms_fraction : float
        In ``"auto"``, a plane facing ``up`` whose inliers' RMS residual is below this fraction of
        ``threshold`` is kept without trying a cylinder (flat to within sensor noise).  A plane
        laid on a curved surface spreads its residuals over the whole threshold (RMS ~0.6 t).
    normal_k : int
        Neighbours of the PCA normals that the cylinder fit needs.
    sac_max_points : int
        Hypotheses are scored on an evenly strided subset of at most this many points; the
        inliers are then taken over all points.
    remove_floor : bool
        Drop the floor (or tote bottom) that leaks into the segment around the item before the
        extraction (see :func:`graspkit.cna.pipeline.remove_support`); the tote's floor height is
        used when a tote is given.
    """

    shape: str = "auto"
    sac_method: str = "prosac"
    threshold: float = 0.005
    max_iterations: int = 1000
    confidence: float = 0.99
    max_planes: int = 3
    min_inliers: int = 12
    cluster_tolerance: float = 0.012
    cylinder_radius_range: tuple[float, float] = (0.01, 0.1)
    normal_weight: float = 0.02
    auto_margin: float = 0.25
    planar_rms_fraction: float = 0.4
    normal_k: int = 16
    sac_max_points: int = 1500
    remove_floor: bool = True

    def __post_init__(self) -> None:
        if self.shape not in ("auto", "plane", "cylinder"):
            raise InvalidParameterError(f"shape must be 'auto', 'plane' or 'cylinder', got {self.shape!r}")
        _positive("ShapeParams", "threshold", self.threshold)
        _in_range("ShapeParams", "confidence", self.confidence, 1e-6, 1 - 1e-12)
        _positive("ShapeParams", "cluster_tolerance", self.cluster_tolerance, allow_zero=True)
        _in_range("ShapeParams", "normal_weight", self.normal_weight, 0.0, 1.0)
        _positive("ShapeParams", "auto_margin", self.auto_margin, allow_zero=True, unit="")
        _in_range("ShapeParams", "planar_rms_fraction", self.planar_rms_fraction, 0.0, 1.0)
        for name, lo in (("max_iterations", 1), ("max_planes", 1), ("min_inliers", 3), ("normal_k", 3),
                         ("sac_max_points", 16)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InvalidParameterError(f"ShapeParams.{name} must be an integer >= {lo}, got {v!r}")
        r = tuple(float(x) for x in np.asarray(self.cylinder_radius_range, dtype=float).reshape(-1))
        if len(r) != 2 or not (0 < r[0] < r[1]) or not all(map(math.isfinite, r)):
            raise InvalidParameterError(
                f"cylinder_radius_range must be (r_min, r_max) with 0 < r_min < r_max m, got {self.cylinder_radius_range!r}"
            )
        object.__setattr__(self, "cylinder_radius_range", r)


# -- stages 3-4 ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class CentroidParams:
    """Centroid of the extracted shape and the points near it (CNA steps 3-4, Eq. 3.8).

    Parameters
    ----------
    max_centroid_distance : float
        Eq. 3.8 threshold: grasp candidates are the shape's points within this L2 distance (m)
        of the shape's centroid.  3 cm: a few cup-widths of choice around the centre.
    candidate_spacing : float
        The shape's points are thinned to one per cell of this size (m) before the patch tests:
        Baxter lands within about 1 cm anyway (thesis 5.3), so denser candidates add cost, not
        choice.  0 keeps every point.
    expand_search : bool
        When no point within the threshold survives the gripper and tilt tests, try the rest of
        the shape (ranked after the central ones) instead of returning nothing.
    centre_on_patch : bool
        Move each candidate to the centroid of the surface under its rim (two mean-shift steps)
        before the gripper test: a narrow face is taken on its midline, and a contact near an
        edge steps back from it, which is what keeps it sealed when the robot lands 1 cm off.
    relax_when_empty : bool
        When no candidate passes the gripper test (but some pass the tilt and wall tests), return
        those, ranked by their least violation, with ``meta["tier"] == 2`` and
        ``info["relaxed"]`` saying why, instead of nothing: a doubtful grasp may still hold, "no
        grasp" never does (the thesis's CNA had no seal test at all).
    max_grasps : int
        Longest list returned (best first).
    """

    max_centroid_distance: float = 0.03
    candidate_spacing: float = 0.01
    expand_search: bool = True
    centre_on_patch: bool = True
    relax_when_empty: bool = True
    max_grasps: int = 32

    def __post_init__(self) -> None:
        _positive("CentroidParams", "max_centroid_distance", self.max_centroid_distance)
        _positive("CentroidParams", "candidate_spacing", self.candidate_spacing, allow_zero=True)
        if isinstance(self.max_grasps, bool) or not isinstance(self.max_grasps, (int, np.integer)) or self.max_grasps < 1:
            raise InvalidParameterError(f"CentroidParams.max_grasps must be an integer >= 1, got {self.max_grasps!r}")


# -- stage 5 -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RollParams:
    """The preassigned "comfortable" roll about the tool z axis (thesis 3.1.3, 5.3).

    The tool x axis is ``roll_reference`` projected onto the plane perpendicular to the approach,
    then turned by ``roll_offset_deg`` about the approach.  With the robot base frame as the cloud
    frame, a reference along the base x axis (forward) reproduces the tuck-arms wrist that made CNA
    independent of Baxter's W1 limits.  It also fixes the x/y axes of the Eq. 3.14 score.

    Parameters
    ----------
    roll_reference : (3,) float or None
        Cloud-frame direction for tool x.  None: the cloud's x axis made perpendicular to ``up``
        (its y axis when x is parallel to ``up``).  Where the approach is parallel to the
        reference, the reference turned 90 degrees about ``up`` is used instead.
    roll_offset_deg : float
        Extra roll about the approach, degrees, in [-180, 180].
    """

    roll_reference: tuple[float, float, float] | None = None
    roll_offset_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.roll_reference is not None:
            object.__setattr__(self, "roll_reference", _vec3("RollParams", "roll_reference", self.roll_reference,
                                                             unit_norm=True))
        _in_range("RollParams", "roll_offset_deg", self.roll_offset_deg, -180.0, 180.0, " deg")


@dataclass(frozen=True)
class PickParams:
    """Pick mode: approach as vertically as possible (thesis 3.1.3).

    Parameters
    ----------
    max_tilt_deg : float
        Candidates whose surface normal is more than this from ``up`` are rejected, and planes
        tilted more are skipped during extraction.  45 degrees: beyond it a vertical arm collides
        with the bin and the vacuum hose pulls on the seal.
    viewpoint : (3,) float or None
        Sensor position used to orient the normals of surfaces nearly parallel to ``up``;
        None orients them away from the segment's centroid.
    """

    max_tilt_deg: float = 45.0
    viewpoint: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        _in_range("PickParams", "max_tilt_deg", self.max_tilt_deg, 0.0, 180.0, " deg")
        if self.viewpoint is not None:
            object.__setattr__(self, "viewpoint", _vec3("PickParams", "viewpoint", self.viewpoint))


# -- stow mode -----------------------------------------------------------------------------------
def ToteGeometry(origin: Any = (0.0, 0.0, 0.0), size: Any = (0.60, 0.39, 0.33),
                 east: Any = (1.0, 0.0, 0.0)) -> Tote:
    """The tote's inner box in the cloud frame (thesis Fig. 3.8), as a :class:`graspkit.workspace.Tote`.

    Kept for the stow-mode keyword names: ``origin`` is the centre of the inner floor (m), ``size``
    the inner length along ``east``, width along north and height along ``up`` (m), ``east`` the
    direction of the east wall (W3).  North is ``up x east``.
    """
    return Tote(inner_size=size, origin=origin, east=east)


#: Inner box of the ARC'17 Amazon tote, about 0.60 x 0.39 x 0.33 m (the size graspkit.scene uses),
#: its floor centred at the cloud origin.
ARC2017_TOTE = ToteGeometry()


@dataclass(frozen=True)
class StowParams:
    """Stow mode: Planar / wall classification and basis frames near the walls (thesis Fig. 3.8).

    Parameters
    ----------
    tilt_threshold_c : float
        Threshold C on the tilt part of the quaternion (``sin(tilt / 2)``) above which a normal
        leaves the Planar class for a wall class.  0.17 is about 20 degrees of tilt.
    basis_tilt_deg : float
        Tilt of the basis frames from the vertical, toward the wall: "about 45 degrees".
    option_step_deg : float
        The basis frame's options, +- this about the wall's axis ("+-30 degrees").
    option_tolerance_deg : float
        A basis option is a grasp only when its approach is within this angle of the surface's
        inward normal (the cup must still seal).
    snap_to_basis : bool
        True (thesis): a tilted surface is approached along a basis frame option.  False: along
        its own normal, with the same classification and wall test.
    tote : ToteGeometry or None
        Tote geometry.  When given (in either mode), a grasp whose tool path crosses a wall is
        dropped, and stow mode classifies in the tote's frame.  None disables the wall test and
        classifies in the frame of the roll reference.
    clearance_length : float
        Length (m) of the tool's path, from the contact back along the approach, that must stay
        ``wall_margin`` inside the tote (up to its rim): the thesis's "not too close to the
        walls" threshold, made geometric.  0.4 m = the 30 cm vacuum tool plus the 10 cm
        pre-grasp stand-off.
    wall_margin : float or None
        Least distance (m) from that tool segment to a wall; None uses the tool's radius (the cup
        radius, or half the Pincher's outer width).
    """

    tilt_threshold_c: float = 0.17
    basis_tilt_deg: float = 45.0
    option_step_deg: float = 30.0
    option_tolerance_deg: float = 20.0
    snap_to_basis: bool = True
    tote: Tote | None = None
    clearance_length: float = 0.40
    wall_margin: float | None = None

    def __post_init__(self) -> None:
        _in_range("StowParams", "tilt_threshold_c", self.tilt_threshold_c, 0.0, 1.0)
        _in_range("StowParams", "basis_tilt_deg", self.basis_tilt_deg, 0.0, 90.0, " deg")
        _in_range("StowParams", "option_step_deg", self.option_step_deg, 0.0, 90.0, " deg")
        _in_range("StowParams", "option_tolerance_deg", self.option_tolerance_deg, 0.0, 180.0, " deg")
        if self.tote is not None and not isinstance(self.tote, Tote):
            if isinstance(self.tote, Mapping):
                kw = dict(self.tote)
                object.__setattr__(self, "tote", ToteGeometry(**kw) if "size" in kw else Tote(**kw))
            else:
                raise InvalidParameterError(f"StowParams.tote must be a graspkit.workspace.Tote or None, got {self.tote!r}")
        _positive("StowParams", "clearance_length", self.clearance_length, allow_zero=True)
        if self.wall_margin is not None:
            _positive("StowParams", "wall_margin", self.wall_margin, allow_zero=True)


# -- grippers ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VacuumParams:
    """Seal test of the vacuum cup on its patch (thesis Table 3.2: 3.5 cm lip).

    The patch is the downsampled cloud within ``patch_radius`` of a candidate.  Its plane fit
    (batched PCA) gives the approach normal, its RMS residual the planarity, and the angular
    coverage of its outer ring whether the lip rests on surface all around.

    Parameters
    ----------
    patch_radius : float or None
        Radius (m) of the support patch under the rim; None takes the gripper's cup radius
        (1.75 cm for the thesis cup).
    seal_radius : float or None
        Radius (m) of the patch whose planarity is tested: the lip seals on a contour between the
        hole and the rim, so by default the middle of the lip (1.375 cm for the thesis cup: 2 cm
        hole, 3.5 cm rim).
    max_patch_rms : float
        Largest RMS distance (m) of the patch to its plane.  2.5 mm passes a 3.85 cm-radius can
        (1 mm of sag under the cup) with sensor noise, and rejects edges and corners.
    max_patch_step : float
        Largest distance (m) of any patch point to the patch plane: a knob or a step under the
        lip breaks the seal even when the RMS is small.  6 mm: a 3.85 cm can sags 4.2 mm at
        the lip's edge from its tangent plane (about 2.5 mm from the fitted plane) plus noise.
    max_normal_deviation_deg : float
        Largest angle between the patch normal and the extracted shape's normal there (a bump,
        a label edge or a neighbouring face); 15 degrees.
    min_lip_coverage : float
        Fewest of the 8 angular sectors of the ring ``[0.5, 1] * patch_radius`` that must hold a
        point, as a fraction: the lip must not hang over an edge or a hole.
    min_lip_spread : float
        Least second moment of the patch across its narrowest in-plane direction, relative to a
        full disc (see :attr:`graspkit.cna.quality.PatchStats.spread`).  0.6 rejects faces
        narrower than ~2.4 cm (2.5 cm as measured on a 5 mm voxel grid), where no lip band of
        2.5 mm fits around the cup's 2 cm hole, and half-discs at an edge.
    edge_margin : float
        Landing error (m) the quality score wants the seal to survive: the surface's clearance
        around the contact (``meta["edge_clearance"]``) beyond the seal contour, up to this
        margin, is rewarded (Baxter: about 1 cm, thesis 5.3).  Not a rejection test.  0
        disables it.
    """

    patch_radius: float | None = None
    seal_radius: float | None = None
    max_patch_rms: float = 0.0025
    max_patch_step: float = 0.006
    max_normal_deviation_deg: float = 15.0
    min_lip_coverage: float = 0.75
    min_lip_spread: float = 0.6
    edge_margin: float = 0.01

    def __post_init__(self) -> None:
        if self.patch_radius is not None:
            _positive("VacuumParams", "patch_radius", self.patch_radius)
        if self.seal_radius is not None:
            _positive("VacuumParams", "seal_radius", self.seal_radius)
        _positive("VacuumParams", "edge_margin", self.edge_margin, allow_zero=True)
        _positive("VacuumParams", "max_patch_rms", self.max_patch_rms)
        _positive("VacuumParams", "max_patch_step", self.max_patch_step)
        _in_range("VacuumParams", "max_normal_deviation_deg", self.max_normal_deviation_deg, 0.0, 180.0, " deg")
        _in_range("VacuumParams", "min_lip_coverage", self.min_lip_coverage, 0.0, 1.0)
        _positive("VacuumParams", "min_lip_spread", self.min_lip_spread, allow_zero=True, unit="")


@dataclass(frozen=True)
class PincherParams:
    """The Pincher on deformable items: pinch at the centre, closing direction free (thesis 5.2).

    Parameters
    ----------
    pinch_depth : float
        How far (m) below the observed surface the fingertips' midpoint is placed, along the
        approach, to take material between the fingers: 1 cm, about Baxter's error along the
        approach (thesis 5.3), so the fingertips still reach the cloth when the arm stops short.
        Never deeper than 3 mm above the segment's lowest point (the floor under a cloth).  The
        observed surface point is ``meta["contact"]``; 0 puts the pose origin there.
    width : float or None
        Opening before closing (m); None takes the gripper's maximum opening (3.5 cm).
    footprint_radius : float or None
        Radius (m) of the surface patch the open fingers cover; None = half the outer width.
    min_footprint_coverage : float
        Fraction of the 8 ring sectors of that footprint holding a point: both fingers must land
        on material.
    support_tolerance : float
        Points within this distance (m) of the tangent plane count as material under the
        footprint (a wrinkled cloth is not flat).
    soft_max_depth : float
        With ``soft`` (the default for the Pincher), the pinch depth comes from the robust pinch
        map (:func:`graspkit.robust.soft_pinch`) instead of ``pinch_depth``, but never deeper
        than this (m): 2 cm, twice Baxter's 1 cm error along the approach (thesis 5.3).  Deeper
        only buries the fingers in a thick soft item.
    """

    pinch_depth: float = 0.01
    width: float | None = None
    footprint_radius: float | None = None
    min_footprint_coverage: float = 0.75
    support_tolerance: float = 0.012
    soft_max_depth: float = 0.02

    def __post_init__(self) -> None:
        _positive("PincherParams", "pinch_depth", self.pinch_depth, allow_zero=True)
        _positive("PincherParams", "soft_max_depth", self.soft_max_depth, allow_zero=True)
        if self.width is not None:
            _positive("PincherParams", "width", self.width)
        if self.footprint_radius is not None:
            _positive("PincherParams", "footprint_radius", self.footprint_radius)
        _in_range("PincherParams", "min_footprint_coverage", self.min_footprint_coverage, 0.0, 1.0)
        _positive("PincherParams", "support_tolerance", self.support_tolerance)


# -- scoring -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ScoringParams:
    """Ranking of the candidates (thesis Eq. 3.14, plus the quality terms).

    Eq. 3.14 is ``S_i = w_x x_dist + w_y y_dist - w_z z_i`` (lower is better).  graspkit scores
    are higher-is-better, so ``score = -S``.  With ``scoring="quality"`` the penalty is
    ``S_i + w_com d_com + w_seal r (1 - q_seal)`` (see :mod:`graspkit.cna.quality`).

    Parameters
    ----------
    scoring : {"quality", "thesis"}
        ``"thesis"``: Eq. 3.14 only.  ``"quality"``: with the seal and centre-of-mass terms.
    w_x, w_y, w_z : float
        Eq. 3.14 weights (thesis ARC'17 values 0.7, 0.7, 0.3).
    w_com : float
        Weight of the lateral centre-of-mass offset (m per m).
    w_seal : float
        Weight of the seal deficit, in patch radii.
    """

    scoring: str = "quality"
    w_x: float = 0.7
    w_y: float = 0.7
    w_z: float = 0.3
    w_com: float = 1.0
    w_seal: float = 1.0

    def __post_init__(self) -> None:
        if self.scoring not in ("quality", "thesis"):
            raise InvalidParameterError(f"scoring must be 'quality' or 'thesis', got {self.scoring!r}")
        for name in ("w_x", "w_y", "w_z", "w_com", "w_seal"):
            _positive("ScoringParams", name, getattr(self, name), allow_zero=True, unit="")


# -- the bundle ----------------------------------------------------------------------------------
_STAGES = {
    "downsample": DownsampleParams,
    "shape_fit": ShapeParams,
    "centroid": CentroidParams,
    "roll": RollParams,
    "pick": PickParams,
    "stow": StowParams,
    "vacuum": VacuumParams,
    "pincher": PincherParams,
    "ranking": ScoringParams,
}


@dataclass(frozen=True)
class CNAParams:
    """All CNA parameters: the mode plus one dataclass per stage.

    Parameters
    ----------
    mode : {"pick", "stow"}
        Pick: approach as vertically as possible.  Stow: Planar / wall classes and basis frames.
    downsample, shape_fit, centroid, roll, pick, stow, vacuum, pincher, ranking
        The stage parameters (see each class).
    """

    mode: str = "pick"
    downsample: DownsampleParams = field(default_factory=DownsampleParams)
    shape_fit: ShapeParams = field(default_factory=ShapeParams)
    centroid: CentroidParams = field(default_factory=CentroidParams)
    roll: RollParams = field(default_factory=RollParams)
    pick: PickParams = field(default_factory=PickParams)
    stow: StowParams = field(default_factory=StowParams)
    vacuum: VacuumParams = field(default_factory=VacuumParams)
    pincher: PincherParams = field(default_factory=PincherParams)
    ranking: ScoringParams = field(default_factory=ScoringParams)

    def __post_init__(self) -> None:
        if self.mode not in ("pick", "stow"):
            raise InvalidParameterError(f"mode must be 'pick' or 'stow', got {self.mode!r}")
        for name, cls in _STAGES.items():
            if not isinstance(getattr(self, name), cls):
                raise InvalidParameterError(f"CNAParams.{name} must be a {cls.__name__}, got {getattr(self, name)!r}")

    @classmethod
    def field_names(cls) -> dict[str, str]:
        """Map of every flat parameter name to its stage (``"leaf_size" -> "downsample"``)."""
        out = {}
        for stage, scls in _STAGES.items():
            for f in fields(scls):
                out[f.name] = stage
        return out

    @classmethod
    def from_kwargs(cls, params: "CNAParams | None" = None, **kwargs: Any) -> "CNAParams":
        """Build from flat names, on top of ``params`` (default :class:`CNAParams()`).

        A name is either ``mode``, a stage name with a stage instance (``stow=StowParams(...)``),
        or any field of a stage (``leaf_size=0.004``, ``tote=ToteGeometry(...)``).  Unknown names
        raise :class:`~graspkit.errors.InvalidParameterError` listing the valid ones.
        """
        base = params if params is not None else cls()
        if not isinstance(base, CNAParams):
            raise InvalidParameterError(f"params must be a CNAParams, got {type(base).__name__}")
        stages, top = route_params(kwargs, _STAGES, owner="CNA", extra=("mode",),
                                   base={name: getattr(base, name) for name in _STAGES})
        changed = {name: obj for name, obj in stages.items() if obj is not getattr(base, name)}
        return replace(base, **top, **changed) if top or changed else base
