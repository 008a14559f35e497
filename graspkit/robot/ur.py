"""A Universal Robots UR5 from example-robot-data carrying the ``wide`` gripper: a free wrist.

The UR5's three wrist joints turn +-2 pi (two full turns, the URDF's limits), so the tool can take
any roll about its approach: there is no dead zone like Baxter's W1 (Table 3.3).  The model is
the ``ur_description/urdf/ur5_robot.urdf`` file that the ``example-robot-data`` wheel installs,
found through the installed distribution's file list like Baxter's (never a hard-coded path),
and loaded with Pinocchio.  The base frame is the URDF's ``base_link``: z up along the shoulder
pan axis, x the direction the arm points at zero joint angles.

The tool is mounted on the flange (the URDF's ``tool0`` frame: z out of the flange along the
wrist-3 axis).  The tool centre point lies ``tool_length`` along the flange z, with the tool's
closing x along the flange x (:class:`URMount`).  For ``wide`` that is 0.15 m.

:class:`URArm` shares :class:`~graspkit.robot.baxter.BaxterArm`'s Pinocchio plumbing (forward
kinematics, collision checks, the seed library, one workspace per thread); only the model, its
tool and its postures differ.

References
----------
Thesis chapter 6 (a robot whose wrist can take any rotation); section 3.2.2 for Baxter.
"""

from __future__ import annotations

import functools
import importlib.metadata
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError, MissingDependencyError
from ..grippers import GripperSpec, get_gripper
from .baxter import BaxterArm

__all__ = ["UR_MODELS", "UR_JOINTS", "HOME_Q", "URMount", "URArm", "ur_description_paths", "load_ur",
           "solve_ur_ik"]

#: The UR models this module knows: name -> (URDF file, SRDF file) under ``ur_description``.
UR_MODELS = {"ur5": ("ur5_robot.urdf", "ur5.srdf")}

#: Joint order (the URDF's).
UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
             "wrist_3_joint")

#: The "home" posture used as first IK seed and comfort reference (rad): elbow up, the tool
#: pointing straight down 0.49 m in front of the base, 0.43 m above it (0.28 m for the
#: ``wide`` tool centre point).
HOME_Q = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])

#: Sideways offset (m) of the tool centre from the pan plane in :data:`HOME_Q` (base frame y).
HOME_Y_OFFSET = 0.10915

#: The pedestal the arm stands on (m): a box under the base plate, part of the collision model.
PEDESTAL_SIZE = (0.20, 0.20, 1.0)


@dataclass(frozen=True)
class URMount:
    """Where the tool sits on the UR flange (``tool0``), in metres.

    The tool frame is the flange frame moved ``tool_length`` along the flange z: tool z (the
    approach) = flange z, tool x (closing) = flange x, tool y = flange y.  A grasp pose is
    therefore ``flange2base @ flange2tool`` with ``flange2tool = [[I, (0, 0, tool_length)], [0, 1]]``.

    Parameters
    ----------
    gripper : str
        Name of the :class:`~graspkit.grippers.GripperSpec` carried (default ``"wide"``).
    tool_length : float or None
        Flange to tool centre point along the flange z (m); ``None`` takes the gripper's own
        ``tool_length`` (0.15 m for ``wide``).
    finger_clearance : float
        The tool's collision body stops this far short of the tool centre point (m), where
        contact with the item is the grasp.
    """

    gripper: str = "wide"
    tool_length: float | None = None
    finger_clearance: float = 0.03

    def __post_init__(self) -> None:
        spec = get_gripper(self.gripper)
        length = spec.tool_length if self.tool_length is None else self.tool_length
        if not 0.0 < length <= 1.0:
            raise InvalidParameterError(f"URMount.tool_length must be in (0, 1] m, got {length}")
        if not 0.0 <= self.finger_clearance < length:
            raise InvalidParameterError(
                f"URMount.finger_clearance must be in [0, tool_length = {length}) m, got {self.finger_clearance}")
        object.__setattr__(self, "tool_length", float(length))

    @property
    def spec(self) -> GripperSpec:
        """The gripper carried."""
        return get_gripper(self.gripper)

    @property
    def kind(self) -> str:
        """Mount kind, for reports: ``"flange"``."""
        return "flange"

    @property
    def flange2tool(self) -> np.ndarray:
        """(4, 4) pose of the tool centre point in the flange frame (``tool0``)."""
        T = np.eye(4)
        T[2, 3] = self.tool_length
        return T

    def body_boxes(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """The tool's collision boxes ``(name, size (3,), centre (3,))`` in the flange frame (m).

        The palm (``palm_width`` x ``palm_depth`` x ``palm_length``) sits right behind the finger
        bases; the finger span (the opening plus both fingers, ``finger_depth`` deep) runs from the
        finger bases to ``finger_clearance`` short of the tool centre point; a coupling of the
        palm's footprint fills any gap between the flange and the palm.
        """
        s = self.spec
        L = float(self.tool_length)
        out = []
        finger_base = L - s.finger_length if s.kind == "parallel" else L - max(s.cup_length, 0.01)
        span_x = (s.max_opening + 2 * s.finger_thickness) if s.kind == "parallel" else s.cup_outer_diameter
        span_y = s.finger_depth if s.kind == "parallel" else s.cup_outer_diameter
        tip = L - self.finger_clearance
        if tip > finger_base + 1e-4:
            out.append(("fingers", np.array([span_x, span_y, tip - finger_base]),
                        np.array([0.0, 0.0, (finger_base + tip) / 2])))
        palm_len = min(s.palm_length, max(finger_base, 0.0))
        palm_w = s.palm_width or span_x
        palm_d = s.palm_depth or span_y
        if palm_len > 1e-4:
            out.append(("palm", np.array([palm_w, palm_d, palm_len]),
                        np.array([0.0, 0.0, finger_base - palm_len / 2])))
        gap = finger_base - palm_len
        if gap > 1e-4:
            r = 2 * s.wrist_radius if s.wrist_radius > 0 else min(palm_w, palm_d)
            out.append(("coupling", np.array([r, r, gap]), np.array([0.0, 0.0, gap / 2])))
        return out


def _find_share_file(relative: str) -> Path | None:
    """``.../robots/<relative>`` of the installed example-robot-data, or ``None``."""
    candidates: list[Path] = []
    try:
        for f in importlib.metadata.files("example-robot-data") or ():
            if str(f).replace("\\", "/").endswith("robots/" + relative):
                candidates.append(Path(f.locate()))
    except importlib.metadata.PackageNotFoundError:
        pass
    for var in ("AMENT_PREFIX_PATH", "ROS_PACKAGE_PATH", "CMAKE_PREFIX_PATH"):
        for prefix in filter(None, os.environ.get(var, "").split(os.pathsep)):
            for sub in ("share/example-robot-data", "example-robot-data", "."):
                candidates.append(Path(prefix) / sub / "robots" / relative)
    return next((p for p in candidates if p.is_file()), None)


def ur_description_paths(robot: str = "ur5") -> tuple[Path, Path, Path]:
    """Locate a UR's URDF, its SRDF and the package root of the installed example-robot-data.

    Returns
    -------
    urdf, srdf : Path
        ``.../robots/ur_description/urdf/ur5_robot.urdf`` and ``.../srdf/ur5.srdf``.
    package_dir : Path
        The folder that contains ``example-robot-data/`` (meshes are ``package://`` URIs).

    Raises
    ------
    InvalidParameterError
        For a model not in :data:`UR_MODELS`.
    MissingDependencyError
        When example-robot-data is not installed or ships no such UR.
    """
    if robot not in UR_MODELS:
        raise InvalidParameterError(f"unknown UR model {robot!r}; known: {sorted(UR_MODELS)}")
    urdf_name, srdf_name = UR_MODELS[robot]
    urdf = _find_share_file(f"ur_description/urdf/{urdf_name}")
    srdf = _find_share_file(f"ur_description/srdf/{srdf_name}")
    if urdf is None or srdf is None:
        raise MissingDependencyError(
            f"the {robot} URDF was not found: install example-robot-data>=4.1 (pip install example-robot-data), "
            "which ships robots/ur_description")
    return urdf, srdf, urdf.parents[4]


@dataclass
class URArm(BaxterArm):
    """A UR arm as a 6-joint Pinocchio model with the tool frame and a collision model.

    The fields are :class:`~graspkit.robot.baxter.BaxterArm`'s (``arm`` is the model name,
    ``"ur5"``; ``tuck`` is :data:`HOME_Q`), plus:

    Attributes
    ----------
    flange_frame : int
        Frame id of ``tool0``.
    wrist_in_tool : (3,) float
        The wrist-3 joint centre in the tool frame: it lies on the tool axis, so it is rigidly
        fixed to the tool whatever wrist 3 does.
    wrist_bound : float
        Largest distance (m) from :attr:`shoulder` to the wrist-3 centre that the links allow
        (triangle inequality along the chain).
    """

    flange_frame: int = -1
    wrist_in_tool: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wrist_bound: float = 0.0


def _box_geometry(pin: Any, name: str, size: np.ndarray, centre: np.ndarray, joint: int, frame: int,
                  flange_in_joint: np.ndarray) -> Any:
    import coal

    local = np.eye(4)
    local[:3, 3] = centre
    return pin.GeometryObject(name, joint, frame, pin.SE3(flange_in_joint @ local), coal.Box(*map(float, size)))


@functools.lru_cache(maxsize=8)
def _load_ur_cached(robot: str, mount: URMount) -> URArm:
    try:
        import pinocchio as pin
    except ImportError as exc:  # pragma: no cover - pin comes with the robot extra
        raise MissingDependencyError("graspkit.robot needs Pinocchio: pip install pin") from exc

    urdf, srdf, package_dir = ur_description_paths(robot)
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(package_dir)])
    # the URDF's ee_link cube sits where the tool is: the tool replaces it
    for g in [g.name for g in geom.geometryObjects if g.name.startswith("ee_link")]:
        geom.removeGeometryObject(g)

    flange = model.getFrameId("tool0")
    w3 = model.getJointId("wrist_3_joint")
    flange_in_joint = np.array(model.frames[flange].placement.homogeneous)
    tool_frame = model.addFrame(pin.Frame(f"{robot}_tool", w3, flange, pin.SE3(flange_in_joint @ mount.flange2tool),
                                          pin.FrameType.OP_FRAME))
    tool_ids = [geom.addGeometryObject(_box_geometry(pin, f"tool_{name}_0", size, centre, w3, tool_frame,
                                                     flange_in_joint))
                for name, size, centre in mount.body_boxes()]

    import coal

    top = np.eye(4)
    top[:3, 3] = [0.0, 0.0, -PEDESTAL_SIZE[2] / 2 - 0.005]  # 5 mm under the base plate
    geom.addGeometryObject(pin.GeometryObject("pedestal_0", 0, 0, pin.SE3(top), coal.Box(*PEDESTAL_SIZE)))
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(model, geom, str(srdf))
    link_of = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    moving = [g.parentJoint > 0 for g in geom.geometryObjects]
    own = {"wrist_3_link", f"{robot}_tool", "tool0", "ee_link"}
    for pair in list(geom.collisionPairs):
        a, b = pair.first, pair.second
        drop = not (moving[a] or moving[b])
        drop |= a in tool_ids and b in tool_ids
        if a in tool_ids or b in tool_ids:
            other = b if a in tool_ids else a
            drop |= link_of[other] in own  # the tool against the link it is bolted to
        if drop:
            geom.removeCollisionPair(pair)

    lower = np.array(model.lowerPositionLimit, dtype=np.float64)
    upper = np.array(model.upperPositionLimit, dtype=np.float64)
    data = model.createData()
    names = tuple(model.names[i] for i in range(1, model.njoints))
    if names != UR_JOINTS:
        raise MissingDependencyError(f"unexpected joints in {urdf}: {names}")
    # Shoulder: the pan axis at shoulder-lift height.  Wrist bound: shoulder-lift offset plus the
    # links from the elbow to wrist 3.
    pin.forwardKinematics(model, data, pin.neutral(model))
    lift = model.getJointId("shoulder_lift_joint")
    shoulder = np.array([0.0, 0.0, data.oMi[lift].translation[2]])
    bound = float(np.linalg.norm(model.jointPlacements[lift].translation[:2]))
    bound += sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(lift + 1, w3 + 1))
    tool_in_joint = flange_in_joint @ mount.flange2tool
    wrist_in_tool = np.linalg.inv(tool_in_joint)[:3, 3]  # the joint origin, in the tool frame
    out = URArm(arm=robot, mount=mount, model=model, data=data, geom_model=geom, geom_data=pin.GeometryData(geom),
                tool_frame=tool_frame, lower=lower, upper=upper, tuck=HOME_Q.copy(), joint_names=names,
                shoulder=shoulder, urdf_path=urdf, srdf_path=srdf, flange_frame=flange,
                wrist_in_tool=wrist_in_tool, wrist_bound=bound)
    out._reach = bound + float(np.linalg.norm(wrist_in_tool))
    return out


def load_ur(robot: str = "ur5", mount: URMount | None = None) -> URArm:
    """Load (once per process) a UR arm with its tool mount.

    Parameters
    ----------
    robot : str
        A name of :data:`UR_MODELS`.
    mount : URMount, optional
        Default ``URMount()``: the ``wide`` gripper, 0.15 m from the flange.

    Returns
    -------
    URArm
        Shared, cached instance: treat it as read-only.
    """
    if robot not in UR_MODELS:
        raise InvalidParameterError(f"unknown UR model {robot!r}; known: {sorted(UR_MODELS)}")
    mount = URMount() if mount is None else mount
    if not isinstance(mount, URMount):
        raise InvalidParameterError(f"mount must be a URMount for a UR arm, got {type(mount).__name__}")
    from .._threads import LOAD_LOCK

    with LOAD_LOCK:
        return _load_ur_cached(robot, mount)


def ur_seeds(arm: URArm, target: np.ndarray, n_library: int, n_random: int, gen: Any,
             extra: Sequence[np.ndarray] = ()) -> Any:
    """IK start configurations in the order tried (a generator).

    First the home posture with the shoulder pan turned towards the target (elbow up, tool
    down), then home itself, the library seeds nearest the target, ``extra``, random ones.
    """
    t = np.asarray(target, dtype=np.float64)[:3, 3]
    r = math.hypot(t[0], t[1])
    aimed = arm.tuck.copy()
    if r > HOME_Y_OFFSET:
        aimed[0] = math.atan2(t[1], t[0]) - math.asin(HOME_Y_OFFSET / r)
    yield aimed
    yield arm.tuck
    if n_library:
        yield from arm.nearest_seeds(target, n_library)
    for s in extra:
        yield np.asarray(s, dtype=np.float64).reshape(6)
    for _ in range(n_random):
        yield arm.lower + (arm.upper - arm.lower) * gen.random(6)


def solve_ur_ik(target: np.ndarray, robot: str | URArm = "ur5", *, mount: URMount | None = None,
                seeds: Sequence[np.ndarray] | None = None, params: Any = None,
                rng: None | int | np.random.Generator = 0) -> Any:
    """IK of one tool pose on a UR arm, with :mod:`graspkit.robot.ik`'s damped-least-squares descent.

    Parameters
    ----------
    target : (4, 4) float
        Wanted ``tool2base`` pose of the tool centre point (m).
    robot : str or URArm
        ``"ur5"`` or a loaded arm.
    mount : URMount, optional
        When ``robot`` is a name.
    seeds : sequence of (6,) float, optional
        Extra start configurations, tried after home and the library seeds.
    params : IKParams, optional
        Solver parameters (the same as Baxter's).
    rng : None, int or Generator
        For the random seeds.

    Returns
    -------
    IKResult
        ``(q, success, error, reason)``; ``reason`` is ``"ok"`` or ``"no_convergence"`` (a free
        wrist has no dead zone).
    """
    import pinocchio as pin

    from .._validate import as_rng
    from ..transforms import check_pose
    from .ik import IKParams, descend_seeds

    a = robot if isinstance(robot, URArm) else load_ur(robot, mount)
    p = params or IKParams()
    T = check_pose(target, name="target")
    if T.shape != (4, 4):
        raise InvalidParameterError(f"target must be one (4, 4) pose, got shape {T.shape}")
    return descend_seeds(a, pin.SE3(T), ur_seeds(a, T, p.n_library_seeds, p.n_random_seeds, as_rng(rng), seeds or ()),
                         p, a.lower, a.upper)
