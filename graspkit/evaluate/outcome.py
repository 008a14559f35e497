"""Grasp outcome model: does grasp-and-lift-10-cm succeed, and if not, why.

:func:`evaluate_poses` is the one batched implementation: it judges many poses of one gripper on
one item in one :class:`~graspkit.evaluate.world.World`, with every ray of every pose in one ray-engine
call.  :func:`grasp_outcome` (one pose) and :func:`graspkit.training.data.label_grasps` (thousands
of candidate poses) both go through it.  The models are in :mod:`.suction` and :mod:`.pincher`; every
constant is a field of :class:`OutcomeParams` and is documented, with its source, in
``docs/evaluation.md``.

References
----------
Thesis chapter 4 (protocol: grasp, lift, binary success) and section 5.3 (failure reasons).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

import numpy as np

from ..errors import InvalidPoseError
from ..grippers import GripperSpec, get_gripper
from ..transforms import check_pose
from . import reasons as R
from .params import OutcomeParams
from .pincher import evaluate_parallel
from .suction import evaluate_suction
from .world import BODY_NAMES, World, make_world

__all__ = ["OutcomeParams", "Outcome", "OutcomeBatch", "evaluate_poses", "grasp_outcome"]


@dataclass(frozen=True)
class Outcome:
    """Result of one grasp-and-lift.

    Attributes
    ----------
    success : bool
        The item was lifted 10 cm and held.
    reason : str
        "" on success, else one of the thesis's categories (:data:`~graspkit.evaluate.reasons.REASONS`).
    detail : str
        A finer explanation with the numbers behind it.
    code : int
        Detail code (:mod:`graspkit.evaluate.reasons`).
    metrics : dict of str to float
        The model's numbers (forces in N, moments in N m, ``margin`` >= 1 when held...).
    """

    success: bool
    reason: str
    detail: str
    code: int = 0
    metrics: Mapping[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN and inf metrics become None)."""
        d = asdict(self)
        d["metrics"] = {k: (float(v) if np.isfinite(v) else None) for k, v in self.metrics.items()}
        return d


@dataclass
class OutcomeBatch:
    """Outcomes of M poses as arrays.

    Attributes
    ----------
    code : (M,) int
        Detail codes (0 = lifted).
    metrics : dict of str to (M,) float
        Per-pose numbers.
    """

    code: np.ndarray
    metrics: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.code)

    @property
    def success(self) -> np.ndarray:
        """(M,) bool."""
        return self.code == R.OK

    @property
    def reasons(self) -> np.ndarray:
        """(M,) str: the thesis category of each failure, "" on success."""
        table = {c: r for c, (r, _) in R.DETAILS.items()}
        return np.array([table[int(c)] for c in self.code], dtype=object)

    def detail(self, i: int) -> str:
        """The detail message of pose ``i``."""
        values: dict[str, object] = {k: float(v[i]) for k, v in self.metrics.items()}
        values["body"] = BODY_NAMES.get(int(self.metrics.get("body", np.full(len(self), -1))[i]), "an obstacle")
        return R.detail_text(int(self.code[i]), values)

    def outcome(self, i: int) -> Outcome:
        """Pose ``i`` as an :class:`Outcome`."""
        c = int(self.code[i])
        return Outcome(success=c == R.OK, reason=R.reason_of(c), detail=self.detail(i), code=c,
                       metrics={k: float(v[i]) for k, v in self.metrics.items()})


def _check_poses(poses: Any) -> np.ndarray:
    arr = np.asarray(poses, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise InvalidPoseError(f"poses must be (4, 4) or (M, 4, 4), got shape {np.shape(poses)}")
    if len(arr) == 0:
        return arr
    return check_pose(arr, name="poses")


def evaluate_poses(
    world: World,
    poses: Any,
    gripper: str | GripperSpec,
    params: OutcomeParams | None = None,
    *,
    chunk: int = 4096,
) -> OutcomeBatch:
    """Judge many grasp poses on one item (the batched core of the outcome model).

    Parameters
    ----------
    world : World
        From :func:`~graspkit.evaluate.world.make_world`.
    poses : (M, 4, 4) or (4, 4) float
        Tool poses in world coordinates.
    gripper : str or GripperSpec
        ``"vacuum"``, ``"pincher"`` or any suction / parallel spec.
    params : OutcomeParams, optional
        Model constants (defaults: the documented values).
    chunk : int
        Poses per ray-engine call (bounds memory; the result does not depend on it).

    Returns
    -------
    OutcomeBatch
    """

    spec = get_gripper(gripper)
    params = params or OutcomeParams()
    arr = _check_poses(poses)
    func = evaluate_suction if spec.is_suction else evaluate_parallel
    codes, mets = [], []
    for start in range(0, len(arr), chunk):
        c, m = func(world, arr[start:start + chunk], spec, params)
        codes.append(c)
        mets.append(m)
    if not codes:
        c, m = func(world, np.eye(4)[None], spec, params)
        return OutcomeBatch(c[:0], {k: v[:0] for k, v in m.items()})
    return OutcomeBatch(np.concatenate(codes), {k: np.concatenate([m[k] for m in mets]) for k in mets[0]})


def grasp_outcome(
    mesh: Any,
    pose: Any,
    gripper: str | GripperSpec,
    *,
    mass: float | None = None,
    scene: Any = None,
    item: Any = None,
    params: OutcomeParams | None = None,
) -> Outcome:
    """Simulate grasp-and-lift-10-cm of one item with one pose.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The item in world coordinates (z up, floor z = 0), metres.
    pose : (4, 4) float
        Tool pose: z = approach into the object, x = closing, origin = cup lip centre or the midpoint
        between the fingertips.
    gripper : str or GripperSpec
        ``"vacuum"`` / ``"pincher"`` or a spec.
    mass : float, optional
        Item mass (kg).  Default: the item's official weight, else 500 kg/m^3 times the volume.
    scene : graspkit.scene.Scene, optional
        The tote and the other items (the target is recognised among ``scene.items``).  None = a
        bare table at z = 0.
    item : SceneItem, ItemSpec or str, optional
        Material flags (porous, deformable, flimsy, has_label), weight and item frame.
    params : OutcomeParams, optional
        Model constants.

    Returns
    -------
    Outcome
        ``.success``, ``.reason`` (a thesis category), ``.detail``, ``.metrics``.

    Examples
    --------
    >>> import trimesh, numpy as np
    >>> book = trimesh.creation.box((0.2, 0.25, 0.02)); _ = book.apply_translation((0, 0, 0.01))
    >>> pose = np.diag([1.0, -1.0, -1.0, 1.0]); pose[:3, 3] = (0, 0, 0.02)
    >>> grasp_outcome(book, pose, "vacuum", mass=0.5).success
    True

    References
    ----------
    Thesis sections 3.2.1, 4.1.3, 5.3.
    """
    world = make_world(mesh, scene=scene, item=item, mass=mass,
                       label_radius=(params or OutcomeParams()).label_radius)
    arr = _check_poses(pose)
    if len(arr) != 1:
        raise InvalidPoseError(f"grasp_outcome takes one (4, 4) pose, got {len(arr)}; use evaluate_poses")
    return evaluate_poses(world, arr, gripper, params).outcome(0)
