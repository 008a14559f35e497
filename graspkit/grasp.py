"""Grasp results: :class:`Grasp` (one pose) and :class:`Grasps` (a struct of arrays).

A grasp pose is a 4x4 ``tool2cloud`` transform: tool z is the approach (from the gripper into
the object), tool x the closing direction of the fingers, and the origin the tool centre point
at the contact (the cup's lip centre, or the midpoint between the fingertips).  Scores are
"higher is better"; :meth:`Grasps.sorted` puts the best first, which is the order a robot
should try them in.

References
----------
DESIGN.md "Poses"; thesis section 3.1.3 (ordered grasp lists handed to IK).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from .errors import GraspkitError, InvalidParameterError, InvalidPoseError
from .transforms import check_pose, quat_xyzw_from_matrix, matrix_from_quat_xyzw, pose_from_rt

__all__ = ["Grasp", "Grasps"]

_JSON_VERSION = 1


@dataclass(frozen=True)
class Grasp:
    """One grasp: a ``tool2cloud`` pose with its score, width and provenance."""

    pose: np.ndarray
    score: float = 0.0
    width: float = float("nan")
    method: str = ""
    gripper: str = ""
    meta: Mapping[str, Any] = field(default_factory=dict)

    @property
    def position(self) -> np.ndarray:
        """(3,) tool centre point in the cloud frame (m)."""
        return self.pose[:3, 3]

    @property
    def approach(self) -> np.ndarray:
        """(3,) tool z axis: the approach direction."""
        return self.pose[:3, 2]

    @property
    def closing(self) -> np.ndarray:
        """(3,) tool x axis: the closing direction of the fingers."""
        return self.pose[:3, 0]

    @property
    def quat_xyzw(self) -> np.ndarray:
        """(4,) orientation quaternion in x, y, z, w order."""
        return quat_xyzw_from_matrix(self.pose[:3, :3])

    def to_ros_pose(self) -> dict[str, dict[str, float]]:
        """``{"position": {x, y, z}, "orientation": {x, y, z, w}}``, as a ROS ``Pose``."""
        p, q = self.position, self.quat_xyzw
        return {
            "position": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
            "orientation": {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])},
        }


class Grasps:
    """Ranked grasps as a struct of arrays.

    Attributes
    ----------
    poses : (M, 4, 4) float64
        ``tool2cloud`` transforms.
    scores : (M,) float64
        Higher is better.
    widths : (M,) float64
        Finger opening at the grasp (m); NaN for suction.
    method, gripper : str
        Planner and gripper names.
    meta : dict of str to (M, ...) arrays
        Per-grasp extras (``"handle_id"``, ``"roll"``, ``"seal_quality"``...).
    info : dict
        Per-call extras; ``info["reason"]`` says why a result is empty.
    """

    __slots__ = ("poses", "scores", "widths", "method", "gripper", "meta", "info")

    def __init__(
        self,
        poses: np.ndarray,
        scores: np.ndarray | None = None,
        widths: np.ndarray | None = None,
        *,
        method: str = "",
        gripper: str = "",
        meta: Mapping[str, np.ndarray] | None = None,
        info: Mapping[str, Any] | None = None,
    ) -> None:
        poses = np.asarray(poses, dtype=np.float64)
        if poses.size == 0:
            poses = poses.reshape(0, 4, 4)
        if poses.ndim == 2:
            poses = poses[None]
        self.poses = check_pose(poses, name="poses")
        m = len(self.poses)
        self.scores = self._column(scores, m, "scores", 0.0)
        self.widths = self._column(widths, m, "widths", np.nan)
        self.method = str(method)
        self.gripper = str(gripper)
        self.meta = {}
        for k, v in dict(meta or {}).items():
            v = np.asarray(v)
            if v.shape[:1] != (m,):
                raise InvalidParameterError(f"meta[{k!r}] has {len(v) if v.ndim else 0} rows, expected {m}")
            self.meta[k] = v
        self.info = dict(info or {})

    @staticmethod
    def _column(values: np.ndarray | None, m: int, name: str, fill: float) -> np.ndarray:
        if values is None:
            return np.full(m, fill, dtype=np.float64)
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
        if arr.shape != (m,):
            raise InvalidParameterError(f"{name} must have {m} entries, got {arr.shape[0]}")
        return arr

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_poses(
        cls,
        poses: np.ndarray,
        scores: np.ndarray | None = None,
        widths: np.ndarray | None = None,
        *,
        method: str = "",
        gripper: str = "",
        meta: Mapping[str, np.ndarray] | None = None,
        info: Mapping[str, Any] | None = None,
    ) -> "Grasps":
        """Build from ``(M, 4, 4)`` poses (validated) and optional scores and widths."""
        return cls(poses, scores, widths, method=method, gripper=gripper, meta=meta, info=info)

    @classmethod
    def empty(cls, reason: str, *, method: str = "", gripper: str = "", **info: Any) -> "Grasps":
        """No grasp, with the reason why (a result, not an exception)."""
        return cls(np.zeros((0, 4, 4)), method=method, gripper=gripper, info={"reason": reason, **info})

    @classmethod
    def concatenate(cls, items: Sequence["Grasps"], *, method: str | None = None) -> "Grasps":
        """Join several results; meta keys missing from some are filled with NaN."""
        items = [g for g in items]
        if not items:
            return cls.empty("nothing to concatenate")
        keys = {k for g in items for k in g.meta}
        meta = {}
        for k in keys:
            cols = []
            for g in items:
                if k in g.meta:
                    cols.append(g.meta[k])
                else:
                    ref = next(h.meta[k] for h in items if k in h.meta)
                    filler = np.full((len(g),) + ref.shape[1:], np.nan if ref.dtype.kind == "f" else 0, ref.dtype)
                    cols.append(filler)
            meta[k] = np.concatenate(cols)
        methods = {g.method for g in items}
        grippers = {g.gripper for g in items}
        return cls(
            np.concatenate([g.poses for g in items]),
            np.concatenate([g.scores for g in items]),
            np.concatenate([g.widths for g in items]),
            method=method if method is not None else "+".join(sorted(methods)),
            gripper="+".join(sorted(grippers)),
            meta=meta,
        )

    # -- sequence protocol ------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.poses)

    def __bool__(self) -> bool:
        return len(self) > 0

    def __iter__(self) -> Iterator[Grasp]:
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, (int, np.integer)):
            i = int(index)
            if not -len(self) <= i < len(self):
                raise IndexError(f"grasp index {i} out of range for {len(self)} grasps")
            return Grasp(self.poses[i].copy(), float(self.scores[i]), float(self.widths[i]), self.method,
                         self.gripper, {k: v[i] for k, v in self.meta.items()})
        return self.take(index)

    def take(self, index: Any) -> "Grasps":
        """Subset by slice, boolean mask or index array, keeping order as given."""
        if isinstance(index, slice):
            idx = np.arange(len(self))[index]
        else:
            idx = np.asarray(index)
            if idx.dtype == bool:
                if idx.shape != (len(self),):
                    raise InvalidParameterError(f"mask has shape {idx.shape}, expected ({len(self)},)")
                idx = np.flatnonzero(idx)
            idx = idx.astype(np.intp).reshape(-1)
        return Grasps(self.poses[idx], self.scores[idx], self.widths[idx], method=self.method,
                      gripper=self.gripper, meta={k: v[idx] for k, v in self.meta.items()}, info=self.info)

    def __repr__(self) -> str:
        head = f"Grasps({len(self)} from {self.method or '?'} for {self.gripper or '?'}"
        if not len(self) and "reason" in self.info:
            head += f", reason={self.info['reason']!r}"
        return head + ")"

    # -- views ------------------------------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        """(M, 3) tool centre points."""
        return self.poses[:, :3, 3]

    @property
    def approaches(self) -> np.ndarray:
        """(M, 3) approach directions (tool z)."""
        return self.poses[:, :3, 2]

    @property
    def closings(self) -> np.ndarray:
        """(M, 3) closing directions (tool x)."""
        return self.poses[:, :3, 0]

    @property
    def quats_xyzw(self) -> np.ndarray:
        """(M, 4) orientation quaternions, x, y, z, w order."""
        return quat_xyzw_from_matrix(self.poses[:, :3, :3]) if len(self) else np.zeros((0, 4))

    @property
    def reason(self) -> str | None:
        """Why the result is empty (or was filtered), if a stage said so."""
        return self.info.get("reason")

    @property
    def best(self) -> Grasp:
        """The highest-scoring grasp; raises :class:`GraspkitError` when empty."""
        if not len(self):
            raise GraspkitError(f"no grasp: {self.reason or 'empty result'}")
        return self[int(np.argmax(self.scores))]

    # -- transforms -------------------------------------------------------------------
    def sorted(self, descending: bool = True) -> "Grasps":
        """Stable sort by score, best first by default."""
        key = -self.scores if descending else self.scores
        return self.take(np.argsort(key, kind="stable"))

    def filter(self, mask: np.ndarray) -> "Grasps":
        """Keep the grasps where ``mask`` is True, in order."""
        return self.take(np.asarray(mask, dtype=bool))

    def top(self, k: int) -> "Grasps":
        """The ``k`` best grasps, best first."""
        return self.sorted()[: max(int(k), 0)]

    def transformed(self, a2b: np.ndarray) -> "Grasps":
        """Re-express the poses in another frame: ``a2b @ pose`` for each grasp."""
        T = check_pose(a2b, name="a2b")
        out = self.take(slice(None))
        out.poses = T @ self.poses
        return out

    def with_meta(self, **columns: np.ndarray) -> "Grasps":
        """A copy with per-grasp meta columns added or replaced."""
        out = self.take(slice(None))
        for k, v in columns.items():
            v = np.asarray(v)
            if v.shape[:1] != (len(self),):
                raise InvalidParameterError(f"meta[{k!r}] must have {len(self)} rows")
            out.meta[k] = v
        return out

    # -- serialisation ----------------------------------------------------------------
    def to_ros_poses(self) -> list[dict[str, dict[str, float]]]:
        """One ROS-style ``Pose`` dict per grasp (position + ``orientation`` x, y, z, w)."""
        return [g.to_ros_pose() for g in self]

    def to_pose_array(self, frame_id: str | None = None, stamp: Any = None) -> dict[str, Any]:
        """A ``geometry_msgs/PoseArray``-shaped dict of the grasps, best first.

        Parameters
        ----------
        frame_id : str, optional
            ``header.frame_id``; defaults to ``info["frame_id"]`` (set when the cloud came from a
            bag), else ``""``.
        stamp : int nanoseconds or {"sec", "nanosec"} dict, optional
            ``header.stamp``; defaults to ``info["stamp"]``, else zero.

        Returns
        -------
        dict
            ``{"header": {"frame_id": str, "stamp": {"sec": int, "nanosec": int}},
            "poses": [{"position": {x, y, z}, "orientation": {x, y, z, w}}, ...]}``: metres and
            unit quaternions in x, y, z, w order, each pose the ``tool2cloud`` transform.
        """
        if stamp is None:
            stamp = self.info.get("stamp", 0)
        if isinstance(stamp, Mapping):
            sec, nanosec = int(stamp.get("sec", 0)), int(stamp.get("nanosec", 0))
        elif isinstance(stamp, (int, np.integer)) and not isinstance(stamp, bool) and stamp >= 0:
            sec, nanosec = divmod(int(stamp), 1_000_000_000)
        else:
            raise InvalidParameterError(f"stamp must be nanoseconds >= 0 or a {{'sec', 'nanosec'}} dict, got {stamp!r}")
        frame = self.info.get("frame_id", "") if frame_id is None else frame_id
        return {"header": {"frame_id": str(frame), "stamp": {"sec": sec, "nanosec": nanosec}},
                "poses": self.to_ros_poses()}

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (poses as position + ``quat_xyzw``, plus the full matrices)."""
        return {
            "version": _JSON_VERSION,
            "method": self.method,
            "gripper": self.gripper,
            "frame": "tool2cloud; z = approach, x = closing",
            "info": _jsonable(self.info),
            "grasps": [
                {
                    "position": g.position.tolist(),
                    "quat_xyzw": g.quat_xyzw.tolist(),
                    "pose": g.pose.tolist(),
                    "score": _num(g.score),
                    "width": _num(g.width),
                    "meta": _jsonable(dict(g.meta)),
                }
                for g in self
            ],
        }

    def to_json(self, **kwargs: Any) -> str:
        """Serialise to a JSON string (see :meth:`from_json`)."""
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Grasps":
        """Inverse of :meth:`to_dict`."""
        try:
            rows = list(data["grasps"])
            if not rows:
                poses = np.zeros((0, 4, 4))
            elif "pose" in rows[0]:
                poses = np.array([r["pose"] for r in rows], dtype=np.float64)
            else:
                poses = pose_from_rt(matrix_from_quat_xyzw(np.array([r["quat_xyzw"] for r in rows])),
                                     np.array([r["position"] for r in rows]))
            scores = [np.nan if r.get("score") is None else r["score"] for r in rows]
            widths = [np.nan if r.get("width") is None else r["width"] for r in rows]
            keys = {k for r in rows for k in r.get("meta", {})}
            meta = {k: np.array([np.nan if r["meta"].get(k) is None else r["meta"][k] for r in rows]) for k in keys}
            return cls(poses.reshape(-1, 4, 4), scores, widths, method=data.get("method", ""),
                       gripper=data.get("gripper", ""), meta=meta, info=data.get("info", {}))
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, GraspkitError):
                raise
            raise InvalidPoseError(f"not a graspkit grasps document: {exc}") from None

    @classmethod
    def from_json(cls, text: str) -> "Grasps":
        """Inverse of :meth:`to_json`."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InvalidPoseError(f"invalid grasps JSON: {exc}") from None
        return cls.from_dict(data)


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return _num(float(obj))
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    return str(obj)
