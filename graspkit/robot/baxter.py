"""Baxter from example-robot-data, loaded with Pinocchio, with the thesis's tool mounts.

The URDF and SRDF are the ``baxter_description`` files that the ``example-robot-data`` wheel
installs; they are found through the installed distribution's file list (never a hard-coded
path).  One arm is kept as a 7-joint Pinocchio model (S0, S1, E0, E1, W0, W1, W2); every other
joint is locked (head straight, other arm tucked by default).  A tool frame is added after W2 for
the chosen :class:`ToolMount`:

* ``"thesis"``: the RobinLab mount of section 3.2.2.  The tool sticks out of the hand
  perpendicular to the wrist, its z axis parallel to the W1 joint axis (at W2 = 0), so rolling the
  tool about its approach is a W1 motion.  The Pincher (35 cm fingers) is on the left arm, the
  vacuum tool (30 cm) on the right arm.
* ``"stock"``: the same tool along the W2 axis at the electric-gripper base, as Baxter ships;
  the roll is then a W2 motion (350.5 degrees of range instead of 210).

Models are cached per process and per ``(arm, mount, other_arm_q)``.

References
----------
Thesis section 3.2.1 (Tables 3.1, 3.2), 3.2.2 (Figure 3.11, Table 3.3).
"""

from __future__ import annotations

import functools
import importlib
import os
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, MissingDependencyError
from ..grippers import PINCHER, VACUUM, GripperSpec, get_gripper

__all__ = [
    "ARMS",
    "JOINT_SUFFIXES",
    "TUCK_Q",
    "UNTUCK_Q",
    "URDF_LOWER",
    "SHOULDER",
    "URDF_UPPER",
    "ToolMount",
    "thesis_mount",
    "stock_mount",
    "default_mount",
    "BaxterArm",
    "load_arm",
    "baxter_description_paths",
    "check_arm",
    "write_urdf",
    "ROBOT_EXTRA",
    "require_robot_extra",
]

#: The install command for the optional robot dependencies (Pinocchio, example-robot-data, yourdfpy).
ROBOT_EXTRA = 'pip install "graspkit[robot]"'


def require_robot_extra(module: str) -> Any:
    """Import one module of the ``robot`` extra, or say how to install it.

    Parameters
    ----------
    module : str
        ``"pinocchio"``, ``"example_robot_data"`` or ``"yourdfpy"``.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingDependencyError
        When the module cannot be imported; the message names the command to run.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(
            f"graspkit.robot needs {module!r}, which is not installed: run {ROBOT_EXTRA}"
        ) from exc

ARMS = ("left", "right")

#: Joint order of one arm (S0 S1 E0 E1 W0 W1 W2), as in Figure 3.11.
JOINT_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")

#: Joint ranges of the URDF (rad, S0..W2), the same for both arms; the loaded model's own
#: ``lower``/``upper`` are read from the file and agree with these.
URDF_LOWER = np.array([-1.70167993878, -2.147, -3.05417993878, -0.05, -3.059, -1.57079632679, -3.059])
URDF_UPPER = np.array([1.70167993878, 1.047, 3.05417993878, 2.618, 3.059, 2.094, 3.059])

#: A point on each arm's S0 axis at shoulder (S1) height, in the base frame (m): the centre from
#: which the azimuth of a grasp is measured.  From the URDF's arm mounts; ``BaxterArm.shoulder``
#: recomputes it from the loaded model.
SHOULDER = {
    "left": np.array([0.024645 + 0.055695 * np.cos(0.7854), 0.219645 + 0.055695 * np.sin(0.7854), 0.399976]),
    "right": np.array([0.024645 + 0.055695 * np.cos(0.7854), -0.219645 - 0.055695 * np.sin(0.7854), 0.399976]),
}

#: Index of W1 and W2 in the arm's 7-vector.
W1_INDEX = 5
W2_INDEX = 6

#: The "tuck-arms" posture of Baxter's own ``tuck_arms.py`` (radians, S0..W2).
TUCK_Q = {
    "left": np.array([-1.0, -2.07, 3.0, 2.55, 0.0, 0.01, 0.0]),
    "right": np.array([1.0, -2.07, -3.0, 2.55, -0.0, 0.01, 0.0]),
}
#: The "untucked" ready posture of the same script (radians, S0..W2).
UNTUCK_Q = {
    "left": np.array([-0.08, -1.0, -1.19, 1.94, 0.67, 1.03, -0.50]),
    "right": np.array([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.50]),
}

#: Distance along the W2 axis from the wrist frame to the electric-gripper base (m): the hand
#: link (0.11355) plus the gripper base joint (0.025) of the URDF.
GRIPPER_BASE_OFFSET = 0.11355 + 0.025

#: Same-side pairs of the head's keep-out spheres and the upper-elbow covers.  The shipped SRDF
#: disables the cross-side pairs only, which makes Baxter's own tuck-arms posture collide; these
#: two are disabled as well.
EXTRA_DISABLED_PAIRS = (
    ("collision_head_link_1", "right_upper_elbow_visual"),
    ("collision_head_link_2", "left_upper_elbow_visual"),
)


def check_arm(arm: str) -> str:
    """Return ``"left"`` or ``"right"`` or raise :class:`InvalidParameterError`."""
    if not isinstance(arm, str) or arm.lower() not in ARMS:
        raise InvalidParameterError(f"arm must be 'left' or 'right', got {arm!r}")
    return arm.lower()


# --------------------------------------------------------------------------------------------
# Tool mounts
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ToolMount:
    """Where a tool sits on Baxter's wrist (the frame after joint W2), in metres.

    Parameters
    ----------
    kind : {"thesis", "stock"}
        ``"thesis"``: tool z along ``side * y_wrist``, parallel to the W1 axis at W2 = 0, tool
        x along ``x_wrist``; the tool centre point is ``tool_length`` out from the W2 axis, at
        ``mount_offset`` along it.  ``"stock"``: tool z along the W2 axis (``z_wrist``), tool x
        along the electric gripper's finger axis (``y_wrist``), the centre point at
        ``mount_offset + tool_length`` along the W2 axis.
    gripper : str
        Name of the :class:`~graspkit.grippers.GripperSpec` the mount carries.
    tool_length : float
        Mount to tool centre point (m): 0.35 for the Pincher, 0.30 for the vacuum tool.
    mount_offset : float
        Distance along the W2 axis from the wrist frame to the mount (m); default the
        electric-gripper base, 0.13855.
    side : {+1, -1}
        Which way the perpendicular tool points (thesis mount only).  :func:`thesis_mount` uses
        -1 on the left arm and +1 on the right, so that in the tuck-arms posture both tools point
        away from the torso.
    tool_radius : float
        Radius of the tool's collision capsule (m).

    References
    ----------
    Thesis section 3.2.2 (the perpendicular mount), Tables 3.1 and 3.2.
    """

    kind: str = "thesis"
    gripper: str = "pincher"
    tool_length: float = 0.35
    mount_offset: float = GRIPPER_BASE_OFFSET
    side: int = 1
    tool_radius: float = 0.025

    def __post_init__(self) -> None:
        if self.kind not in ("thesis", "stock"):
            raise InvalidParameterError(f"ToolMount.kind must be 'thesis' or 'stock', got {self.kind!r}")
        if not 0.0 < self.tool_length <= 1.0:
            raise InvalidParameterError(f"ToolMount.tool_length must be in (0, 1] m, got {self.tool_length}")
        if not 0.0 <= self.mount_offset <= 0.5:
            raise InvalidParameterError(f"ToolMount.mount_offset must be in [0, 0.5] m, got {self.mount_offset}")
        if self.side not in (1, -1):
            raise InvalidParameterError(f"ToolMount.side must be +1 or -1, got {self.side}")
        if not 0.0 < self.tool_radius <= 0.1:
            raise InvalidParameterError(f"ToolMount.tool_radius must be in (0, 0.1] m, got {self.tool_radius}")
        get_gripper(self.gripper)

    @property
    def spec(self) -> GripperSpec:
        """The gripper carried by the mount."""
        return get_gripper(self.gripper)

    @property
    def wrist2tool(self) -> np.ndarray:
        """(4, 4) pose of the tool frame (centre point) in the wrist frame (after W2)."""
        T = np.eye(4)
        if self.kind == "thesis":
            s = float(self.side)
            # columns: x = x_w, y = z × x, z = s * y_w
            T[:3, 0] = [1.0, 0.0, 0.0]
            T[:3, 1] = [0.0, 0.0, -s]
            T[:3, 2] = [0.0, s, 0.0]
            T[:3, 3] = [0.0, s * self.tool_length, self.mount_offset]
        else:
            T[:3, 0] = [0.0, 1.0, 0.0]
            T[:3, 1] = [-1.0, 0.0, 0.0]
            T[:3, 2] = [0.0, 0.0, 1.0]
            T[:3, 3] = [0.0, 0.0, self.mount_offset + self.tool_length]
        return T

    @property
    def wrist2mount(self) -> np.ndarray:
        """(4, 4) pose of the mount point (tool base, same axes as the tool) in the wrist frame."""
        T = self.wrist2tool.copy()
        T[:3, 3] -= T[:3, 2] * self.tool_length
        return T

    @property
    def roll_joint(self) -> int:
        """Index (in S0..W2) of the joint that rolls the tool: W1 for the thesis mount, W2 stock."""
        return W1_INDEX if self.kind == "thesis" else W2_INDEX


def thesis_mount(arm: str, **changes: Any) -> ToolMount:
    """The RobinLab mount: Pincher (35 cm) on the left arm, vacuum (30 cm) on the right arm."""
    arm = check_arm(arm)
    spec = PINCHER if arm == "left" else VACUUM
    base = dict(kind="thesis", gripper=spec.name, tool_length=spec.tool_length,
                side=-1 if arm == "left" else 1, tool_radius=0.025 if arm == "left" else 0.02)
    base.update(changes)
    return ToolMount(**base)


def stock_mount(arm: str, **changes: Any) -> ToolMount:
    """The same tool as :func:`thesis_mount`, but along the W2 axis at the gripper base."""
    return thesis_mount(arm, kind="stock", **changes)


def default_mount(arm: str, mount: ToolMount | str | None = None) -> ToolMount:
    """Resolve ``None`` / ``"thesis"`` / ``"stock"`` / a :class:`ToolMount` for ``arm``."""
    if isinstance(mount, ToolMount):
        return mount
    if mount is None or mount == "thesis":
        return thesis_mount(arm)
    if mount == "stock":
        return stock_mount(arm)
    raise InvalidParameterError(f"mount must be 'thesis', 'stock' or a ToolMount, got {mount!r}")


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------
def baxter_description_paths() -> tuple[Path, Path, Path]:
    """Locate the Baxter URDF, its SRDF and the package root of the installed example-robot-data.

    Returns
    -------
    urdf, srdf : Path
        ``.../robots/baxter_description/urdf/baxter.urdf`` and ``.../srdf/baxter_manipulation.srdf``.
    package_dir : Path
        The folder that contains ``example-robot-data/`` (meshes are ``package://`` URIs).

    Raises
    ------
    MissingDependencyError
        When example-robot-data is not installed or ships no Baxter.
    """
    # The wheel's files sit under ``cmeel.prefix`` in a site directory: a few stat calls find them
    # without reading the installed distributions' file lists (importlib.metadata, 20-40 ms).
    tail = Path("cmeel.prefix", "share", "example-robot-data", "robots", "baxter_description", "urdf", "baxter.urdf")
    for entry in sys.path:
        urdf = Path(entry or ".") / tail
        srdf = urdf.parents[1] / "srdf" / "baxter_manipulation.srdf"
        if urdf.is_file() and srdf.is_file():
            return urdf, srdf, urdf.parents[4]
    import importlib.metadata

    candidates: list[Path] = []
    try:
        for f in importlib.metadata.files("example-robot-data") or ():
            if str(f).replace("\\", "/").endswith("robots/baxter_description/urdf/baxter.urdf"):
                candidates.append(Path(f.locate()))
    except importlib.metadata.PackageNotFoundError:
        pass
    # ROS-style installs (robotpkg, conda, apt) put the package on one of these paths.
    for var in ("AMENT_PREFIX_PATH", "ROS_PACKAGE_PATH", "CMAKE_PREFIX_PATH"):
        for prefix in filter(None, os.environ.get(var, "").split(os.pathsep)):
            for sub in ("share/example-robot-data", "example-robot-data", "."):
                p = Path(prefix) / sub / "robots" / "baxter_description" / "urdf" / "baxter.urdf"
                candidates.append(p)
    for urdf in candidates:
        srdf = urdf.parents[1] / "srdf" / "baxter_manipulation.srdf"
        if urdf.is_file() and srdf.is_file():
            return urdf, srdf, urdf.parents[4]
    raise MissingDependencyError(
        "Baxter's URDF was not found: example-robot-data>=4.1, which ships robots/baxter_description, "
        f"is not installed: run {ROBOT_EXTRA}"
    )


# --------------------------------------------------------------------------------------------
# Model
# --------------------------------------------------------------------------------------------
class _PerThread:
    """A dataclass field holding one copy per thread of a Pinocchio workspace (``Data``).

    Pinocchio's ``Data`` and ``GeometryData`` are scratch space that every kinematics call
    writes; a cached arm shared by several threads gets a fresh copy in each thread (made by
    ``make(arm)``), and the thread that built the arm keeps the original.
    """

    def __init__(self, make: Any) -> None:
        self.make = make

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            raise AttributeError(self.name)  # no dataclass default
        local = obj.__dict__["_per_thread"]
        if not hasattr(local, self.name):
            setattr(local, self.name, self.make(obj))
        return getattr(local, self.name)

    def __set__(self, obj: Any, value: Any) -> None:
        if "_per_thread" not in obj.__dict__:
            obj.__dict__["_per_thread"] = threading.local()
        setattr(obj.__dict__["_per_thread"], self.name, value)


def _new_geometry_data(arm: "BaxterArm") -> Any:
    import pinocchio as pin

    return pin.GeometryData(arm.geom_model)


@dataclass
class BaxterArm:
    """One Baxter arm as a 7-joint Pinocchio model with a tool frame and a collision model.

    Attributes
    ----------
    arm : str
        ``"left"`` or ``"right"``.
    mount : ToolMount
        The tool on the wrist.
    model, data : pinocchio.Model, pinocchio.Data
        The reduced kinematic model (``nq = 7``, joints S0..W2) and its workspace (one ``data``
        per thread, so a shared arm is safe to use from several threads).
    geom_model, geom_data : pinocchio.GeometryModel, pinocchio.GeometryData
        Collision geometry: the robot's own links, the rest of the body fixed, plus a capsule
        for the tool; adjacent pairs removed through the SRDF.
    tool_frame : int
        Frame id of the tool centre point.
    lower, upper : (7,) float
        Joint limits from the URDF (rad).
    tuck : (7,) float
        The tuck-arms posture.
    """

    arm: str
    mount: ToolMount
    model: Any
    data: Any = _PerThread(lambda arm: arm.model.createData())  # type: ignore[assignment]
    geom_model: Any
    geom_data: Any = _PerThread(_new_geometry_data)  # type: ignore[assignment]
    tool_frame: int
    lower: np.ndarray
    upper: np.ndarray
    tuck: np.ndarray
    joint_names: tuple[str, ...]
    shoulder: np.ndarray = field(default_factory=lambda: np.zeros(3))
    urdf_path: Path | None = None
    srdf_path: Path | None = None
    other_arm_q: tuple[float, ...] = ()

    # -- kinematics -----------------------------------------------------------------------
    def check_q(self, q: Any) -> np.ndarray:
        """Validate a ``(nq,)`` configuration (rad): 7 joints for a Baxter arm."""
        q = np.asarray(q, dtype=np.float64).reshape(-1)
        n = self.model.nq
        if q.shape != (n,) or not np.isfinite(q).all():
            raise InvalidParameterError(f"q must be {n} finite joint angles {', '.join(self.joint_names)} (rad), "
                                        f"got shape {q.shape}")
        return q

    def fk(self, q: Any, frame: str | int | None = None) -> np.ndarray:
        """(4, 4) pose of the tool frame (or another frame of the model) in the robot base."""
        import pinocchio as pin

        q = self.check_q(q)
        fid = self.tool_frame if frame is None else (frame if isinstance(frame, int) else self.model.getFrameId(frame))
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[fid].homogeneous)

    def fk_batch(self, qs: Any) -> np.ndarray:
        """(M, 4, 4) tool poses for ``(M, nq)`` configurations."""
        import pinocchio as pin

        qs = np.asarray(qs, dtype=np.float64).reshape(-1, self.model.nq)
        out = np.empty((len(qs), 4, 4))
        for i, q in enumerate(qs):  # one C++ call per configuration
            pin.forwardKinematics(self.model, self.data, q)
            out[i] = pin.updateFramePlacement(self.model, self.data, self.tool_frame).homogeneous
        return out

    def within_limits(self, q: Any, tol: float = 1e-9) -> np.ndarray:
        """Boolean per configuration ``(..., 7)``: every joint inside its URDF range."""
        q = np.asarray(q, dtype=np.float64)
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)

    # -- collisions -----------------------------------------------------------------------
    def self_collision(self, q: Any) -> bool:
        """True when the arm or its tool touches the robot's body or the other arm."""
        import pinocchio as pin

        q = self.check_q(q)
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data, q)
        return bool(pin.computeCollisions(self.geom_model, self.geom_data, True))

    def colliding_pairs(self, q: Any) -> list[tuple[str, str]]:
        """Names of every colliding geometry pair at ``q`` (slower than :meth:`self_collision`)."""
        import pinocchio as pin

        q = self.check_q(q)
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data, q)
        pin.computeCollisions(self.geom_model, self.geom_data, False)
        out = []
        for k, res in enumerate(self.geom_data.collisionResults):
            if res.isCollision():
                pair = self.geom_model.collisionPairs[k]
                out.append((self.geom_model.geometryObjects[pair.first].name,
                            self.geom_model.geometryObjects[pair.second].name))
        return out

    def nearest_seeds(self, target: np.ndarray, k: int = 3) -> np.ndarray:
        """``(k, nq)`` configurations from a fixed random library whose tool pose is closest to ``target``.

        The library (2048 configurations drawn uniformly inside the joint limits with seed 0, and
        their tool poses) is built on first use.  Distance = position error (m) + 0.3 m x the
        rotation error (rad, chordal).
        """
        from .ik_batch import seed_library

        qs, pos, rot = seed_library(self)
        T = np.asarray(target, dtype=np.float64)
        d = pos - T[:3, 3]
        dp = np.sqrt(np.einsum("ij,ij->i", d, d))
        # chordal rotation distance ||R_i - R||_F / sqrt(8) = sqrt((3 - tr(R_i^T R)) / 4)
        dr = np.sqrt(np.maximum(3.0 - rot @ T[:3, :3].ravel(), 0.0) / 4.0)
        cost = dp + 0.3 * dr
        idx = np.argpartition(cost, k)[:k] if k < len(qs) else np.arange(len(qs))
        return qs[idx[np.argsort(cost[idx])]]

    @property
    def reach_radius(self) -> float:
        """Upper bound (m) on the distance from the shoulder (S1 axis) to the tool centre point."""
        return float(self._reach)

    _reach: float = 0.0
    _library: Any = None


def _set_arm(model: Any, q_full: np.ndarray, arm: str, values: np.ndarray) -> None:
    for suffix, v in zip(JOINT_SUFFIXES, values):
        jid = model.getJointId(f"{arm}_{suffix}")
        q_full[model.joints[jid].idx_q] = v


def _tool_geometry(pin: Any, arm: str, mount: ToolMount, parent_joint: int, parent_frame: int,
                   wrist_placement: np.ndarray) -> Any:
    """A capsule from the mount to 3 cm short of the tool centre point (contact is allowed there)."""
    import coal

    length = max(mount.tool_length - 0.03, 0.01)
    capsule = coal.Capsule(mount.tool_radius, length)
    local = mount.wrist2mount.copy()
    local[:3, 3] += local[:3, 2] * (length / 2)  # capsule centred on its axis
    placement = pin.SE3(wrist_placement) * pin.SE3(local)
    obj = pin.GeometryObject(f"{arm}_tool_0", parent_joint, parent_frame, placement, capsule)
    return obj


@functools.lru_cache(maxsize=16)
def _load_arm_cached(arm: str, mount: ToolMount, other_arm_q: tuple[float, ...]) -> BaxterArm:
    pin = require_robot_extra("pinocchio")

    urdf, srdf, package_dir = baxter_description_paths()
    full = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(full, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(package_dir)])

    other = "right" if arm == "left" else "left"
    q_ref = pin.neutral(full)
    _set_arm(full, q_ref, other, np.asarray(other_arm_q))
    _set_arm(full, q_ref, arm, TUCK_Q[arm])
    keep = {full.getJointId(f"{arm}_{s}") for s in JOINT_SUFFIXES}
    lock = [j for j in range(1, full.njoints) if j not in keep]

    # The thesis tools replace the electric gripper: drop its collision bodies on this arm.
    prefix = "l_gripper" if arm == "left" else "r_gripper"
    drop_names = [g.name for g in geom.geometryObjects
                  if g.name.startswith(prefix) or g.name.startswith(f"{arm}_gripper_base_link")]
    for name in drop_names:
        geom.removeGeometryObject(name)

    model, geom_model = pin.buildReducedModel(full, geom, lock, q_ref)

    w2 = model.getJointId(f"{arm}_w2")
    wrist_frame = model.getFrameId(f"{arm}_wrist")
    wrist_in_joint = np.array(model.frames[wrist_frame].placement.homogeneous)
    tool_frame = model.addFrame(pin.Frame(f"{arm}_tool", w2, wrist_frame, pin.SE3(wrist_in_joint @ mount.wrist2tool),
                                          pin.FrameType.OP_FRAME))
    tool_geom = _tool_geometry(pin, arm, mount, w2, tool_frame, wrist_in_joint)
    tool_id = geom_model.addGeometryObject(tool_geom)

    # Collision pairs: every pair with a moving body, minus the SRDF's disabled pairs, minus
    # the extra same-side head pairs, minus the tool against its own hand and forearm.
    geom_model.addAllCollisionPairs()
    pin.removeCollisionPairs(model, geom_model, str(srdf))
    names = [g.name for g in geom_model.geometryObjects]
    link_of = [model.frames[g.parentFrame].name for g in geom_model.geometryObjects]
    moving = [g.parentJoint > 0 for g in geom_model.geometryObjects]
    own = {f"{arm}_wrist", f"{arm}_hand_link", f"{arm}_lower_forearm", f"{arm}_tool",
           f"{arm}_hand_camera_link", f"{arm}_hand_range_link", f"{arm}_hand_accelerometer_link"}
    extra = {frozenset(p) for p in EXTRA_DISABLED_PAIRS}
    for pair in list(geom_model.collisionPairs):
        a, b = pair.first, pair.second
        drop = not (moving[a] or moving[b])
        drop |= frozenset((link_of[a], link_of[b])) in extra
        if tool_id in (a, b):
            other_link = link_of[b] if a == tool_id else link_of[a]
            drop |= other_link in own
        if drop:
            geom_model.removeCollisionPair(pair)
    del names

    lower = np.array(model.lowerPositionLimit, dtype=np.float64)
    upper = np.array(model.upperPositionLimit, dtype=np.float64)
    data = model.createData()
    geom_data = pin.GeometryData(geom_model)
    joint_names = tuple(model.names[i] for i in range(1, model.njoints))
    # Shoulder = the S0 axis at S1 height; reach bound = chain length from S1 + tool.
    pin.forwardKinematics(model, data, pin.neutral(model))
    s0 = model.getJointId(f"{arm}_s0")
    s1 = model.getJointId(f"{arm}_s1")
    shoulder = np.array(data.oMi[s0].translation)
    shoulder[2] = data.oMi[s1].translation[2]
    chain = sum(np.linalg.norm(model.jointPlacements[j].translation) for j in range(s1 + 1, model.njoints))
    tool_reach = float(np.linalg.norm(mount.wrist2tool[:3, 3]))
    out = BaxterArm(arm=arm, mount=mount, model=model, data=data, geom_model=geom_model, geom_data=geom_data,
                    tool_frame=tool_frame, lower=lower, upper=upper, tuck=TUCK_Q[arm].copy(),
                    joint_names=joint_names, shoulder=shoulder, urdf_path=urdf, srdf_path=srdf,
                    other_arm_q=other_arm_q)
    out._reach = chain + tool_reach
    return out


def load_arm(arm: str = "left", mount: ToolMount | str | None = None, *,
             other_arm_q: Any = None) -> BaxterArm:
    """Load (once per process) one Baxter arm with a tool mount.

    Parameters
    ----------
    arm : {"left", "right"}
        The arm; the thesis puts the Pincher on the left and the vacuum on the right.
    mount : ToolMount, "thesis" or "stock", optional
        The tool mount; default :func:`thesis_mount` for the arm.
    other_arm_q : (7,) float, optional
        Posture of the other arm (a fixed obstacle); default its tuck-arms posture.

    Returns
    -------
    BaxterArm
        Shared, cached instance: treat it as read-only.

    References
    ----------
    Thesis section 3.2.2.
    """
    arm = check_arm(arm)
    mount = default_mount(arm, mount)
    other = "right" if arm == "left" else "left"
    q_other = TUCK_Q[other] if other_arm_q is None else np.asarray(other_arm_q, dtype=np.float64).reshape(-1)
    if q_other.shape != (7,) or not np.isfinite(q_other).all():
        raise InvalidParameterError(f"other_arm_q must be 7 finite joint angles, got shape {q_other.shape}")
    from .._threads import LOAD_LOCK

    with LOAD_LOCK:  # one load even when several threads ask at once
        return _load_arm_cached(arm, mount, tuple(float(v) for v in q_other))


def _rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (fixed x, y, z axes) of a rotation: ``R = Rz(y) Ry(p) Rx(r)``."""
    p = float(-np.arcsin(np.clip(R[2, 0], -1.0, 1.0)))
    if abs(R[2, 0]) < 1 - 1e-9:
        return float(np.arctan2(R[2, 1], R[2, 2])), p, float(np.arctan2(R[1, 0], R[0, 0]))
    return float(np.arctan2(-R[1, 2], R[1, 1])), p, 0.0  # gimbal lock: put it all in roll


def write_urdf(path: str | Path, mounts: dict[str, ToolMount] | None = None, *,
               absolute_meshes: bool = False) -> Path:
    """Write Baxter's URDF with a ``{arm}_tool`` link per mount (for MoveIt, yourdfpy, RViz).

    Each tool link hangs on a fixed joint ``{arm}_tool_joint`` from ``{arm}_wrist`` at the
    mount's ``wrist2tool`` pose, its frame at the tool centre point (z = approach, x = closing),
    with a cylinder from the mount to the tip as visual and collision geometry.

    Parameters
    ----------
    path : str or Path
        Output file.
    mounts : dict of arm to ToolMount, optional
        Default: the thesis mounts on both arms.
    absolute_meshes : bool
        Rewrite ``package://`` mesh URIs as absolute file paths (for tools without a ROS
        package path).

    References
    ----------
    Thesis section 3.2.2.
    """
    import xml.etree.ElementTree as ET

    urdf, _, package_dir = baxter_description_paths()
    tree = ET.parse(urdf)
    root = tree.getroot()
    mounts = mounts if mounts is not None else {a: thesis_mount(a) for a in ARMS}
    for arm, mount in mounts.items():
        arm = check_arm(arm)
        T = mount.wrist2tool
        r, p, y = _rpy_from_matrix(T[:3, :3])
        link = ET.SubElement(root, "link", name=f"{arm}_tool")
        for tag in ("visual", "collision"):
            el = ET.SubElement(link, tag)
            # the cylinder's axis is its local z: centre it half a tool length behind the tip
            ET.SubElement(el, "origin", xyz=f"0 0 {-mount.tool_length / 2:.6f}", rpy="0 0 0")
            geo = ET.SubElement(el, "geometry")
            ET.SubElement(geo, "cylinder", radius=f"{mount.tool_radius:.4f}", length=f"{mount.tool_length:.4f}")
        joint = ET.SubElement(root, "joint", name=f"{arm}_tool_joint", type="fixed")
        ET.SubElement(joint, "origin", xyz=" ".join(f"{v:.6f}" for v in T[:3, 3]), rpy=f"{r:.9f} {p:.9f} {y:.9f}")
        ET.SubElement(joint, "parent", link=f"{arm}_wrist")
        ET.SubElement(joint, "child", link=f"{arm}_tool")
    if absolute_meshes:
        for mesh in root.iter("mesh"):
            fn = mesh.get("filename", "")
            if fn.startswith("package://"):
                mesh.set("filename", str(package_dir / fn[len("package://"):]))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tree.write(out, encoding="utf-8", xml_declaration=True)
    return out
