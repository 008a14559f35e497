"""Write ROS bags without ROS: clouds as ``sensor_msgs/PointCloud2``, grasps as ``geometry_msgs/PoseArray``.

The output kind follows the path: ``.bag`` is a ROS 1 bag, ``.mcap`` and ``.db3`` are single ROS 2
storage files (readable by ``ros2 bag``, Foxglove and rosbags), any other path a ROS 2 bag folder
(``metadata.yaml`` + sqlite3).  Written through ``rosbags`` (the ``graspkit[ros]`` extra).

>>> from graspkit.cloud._bag_write import write_bag                       # doctest: +SKIP
>>> write_bag("scene.mcap", [("/camera/points", 0, cloud)], frame_id="camera")  # doctest: +SKIP
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from ..errors import CloudFormatError, InvalidParameterError
from ._bag import _DATATYPES, POINTCLOUD2, _rosbags, _typestore, stamp_dict
from .types import PointsLike, as_cloud

__all__ = ["write_bag", "POSE_ARRAY", "pointcloud2_layout"]

POSE_ARRAY = "geometry_msgs/msg/PoseArray"
_FLOAT = {"float32": 7, "float64": 8}


def pointcloud2_layout(cloud: PointsLike, *, coords_dtype: str = "float32", big_endian: bool = False,
                       pad_bytes: int = 0) -> tuple[list[tuple[str, int, int, int]], int, np.ndarray]:
    """Fields ``(name, offset, datatype, count)``, ``point_step`` and the packed ``(N, point_step)`` bytes.

    x/y/z (and normals) in ``coords_dtype``; ``rgb`` (N, 3) uint8 packed into one FLOAT32 ``rgb``
    (``rgba`` UINT32 when there is an ``alpha`` field) the way PCL packs it; other numeric fields
    keep their dtype.  ``pad_bytes`` of zeros follow every point.
    """
    c = as_cloud(cloud, name="cloud")
    if coords_dtype not in _FLOAT:
        raise InvalidParameterError(f"coords_dtype must be one of {sorted(_FLOAT)}, got {coords_dtype!r}")
    if int(pad_bytes) < 0:
        raise InvalidParameterError(f"pad_bytes must be >= 0, got {pad_bytes}")
    order = ">" if big_endian else "<"
    n = len(c)
    cols: list[tuple[str, int, np.ndarray]] = [(a, _FLOAT[coords_dtype], c.points[:, j]) for j, a in enumerate("xyz")]
    for name, arr in c.fields.items():
        arr = np.asarray(arr)
        if name == "normals":
            cols += [(f"normal_{a}", _FLOAT[coords_dtype], arr[:, j]) for j, a in enumerate("xyz")]
        elif name == "rgb":
            rgb = arr.astype(np.uint32)
            bits = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
            if "alpha" in c.fields:
                bits = bits | (np.asarray(c.fields["alpha"]).astype(np.uint32) << 24)
                cols.append(("rgba", 6, bits))
            else:
                cols.append(("rgb", 7, bits.view(np.float32)))
        elif name != "alpha":
            code = {v: k for k, v in _DATATYPES.items()}
            key = arr.dtype.newbyteorder("=").str[1:]
            if key not in code:
                raise CloudFormatError(f"field {name!r} of dtype {arr.dtype} has no PointField datatype")
            cols.append((name, code[key], arr))
    names, formats, offsets, fields = [], [], [], []
    off = 0
    for name, datatype, arr in cols:
        count = arr.shape[1] if arr.ndim == 2 else 1
        base = np.dtype(order + _DATATYPES[datatype])
        names.append(name)
        formats.append((base, (count,)) if count > 1 else base)
        offsets.append(off)
        fields.append((name, off, datatype, count))
        off += base.itemsize * count
    step = off + int(pad_bytes)
    rec = np.zeros(n, dtype=np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step}))
    for name, datatype, arr in cols:
        rec[name] = arr.view(np.float32) if datatype == 7 and arr.dtype == np.uint32 else arr
    return fields, step, rec.view(np.uint8).reshape(n, step)


def _pointcloud2(store: Any, ros1: bool, cloud: Any, frame_id: str, stamp_ns: int, opts: Mapping[str, Any]) -> Any:
    c = as_cloud(cloud, name="cloud")
    fields, step, data = pointcloud2_layout(c, **opts)
    T = store.types
    pf = [T["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=d, count=k) for n, o, d, k in fields]
    width, height = (c.width, c.height) if c.is_organized else (len(c), 1)
    return T[POINTCLOUD2](
        header=_header(store, ros1, frame_id, stamp_ns), height=height, width=width, fields=pf,
        is_bigendian=bool(opts.get("big_endian", False)), point_step=step, row_step=step * width,
        data=np.ascontiguousarray(data).reshape(-1), is_dense=bool(c.finite_mask.all()),
    )


def _header(store: Any, ros1: bool, frame_id: str, stamp_ns: int) -> Any:
    T = store.types
    t = stamp_dict(stamp_ns)
    stamp = T["builtin_interfaces/msg/Time"](sec=t["sec"], nanosec=t["nanosec"])
    if ros1:
        return T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame_id)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def _pose_array(store: Any, ros1: bool, pa: Mapping[str, Any]) -> Any:
    T = store.types
    h = pa["header"]
    stamp_ns = int(h["stamp"]["sec"]) * 1_000_000_000 + int(h["stamp"]["nanosec"])
    poses = [
        T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](**{k: float(v) for k, v in p["position"].items()}),
            orientation=T["geometry_msgs/msg/Quaternion"](**{k: float(v) for k, v in p["orientation"].items()}),
        )
        for p in pa["poses"]
    ]
    return T[POSE_ARRAY](header=_header(store, ros1, str(h["frame_id"]), stamp_ns), poses=poses)


def write_bag(
    path: str | os.PathLike,
    records: Iterable[tuple[str, int, Any]],
    *,
    frame_id: str = "map",
    coords_dtype: str = "float32",
    big_endian: bool = False,
    pad_bytes: int = 0,
) -> Path:
    """Write clouds and pose arrays to a new bag.

    Parameters
    ----------
    path : str or path-like
        ``.bag`` (ROS 1), ``.mcap`` / ``.db3`` (one ROS 2 storage file) or a folder (ROS 2,
        sqlite3).  It must not exist yet.
    records : iterable of (topic, time_ns, payload)
        ``payload`` is a cloud (Cloud or (N, 3) array: a PointCloud2 stamped ``time_ns`` in
        ``frame_id``, or the cloud's own header if it has one) or a
        :meth:`graspkit.Grasps.to_pose_array` dict (a PoseArray).  ``time_ns`` is the record time.
    frame_id : str
        Frame of clouds that carry none.
    coords_dtype, big_endian, pad_bytes
        PointCloud2 layout: see :func:`pointcloud2_layout`.

    Returns
    -------
    Path
        The bag written.

    Raises
    ------
    InvalidParameterError
        The path exists already, or a bad layout option.
    """
    _rosbags()
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    p = Path(path)
    if p.exists():
        raise InvalidParameterError(f"{p} exists already; write_bag creates new bags only")
    suffix = p.suffix.lower()
    ros1 = suffix == ".bag"
    store = _typestore(ros1)
    opts = {"coords_dtype": coords_dtype, "big_endian": big_endian, "pad_bytes": pad_bytes}
    tmp = None
    if ros1:
        writer: Any = Writer1(p)
    else:
        target = p
        if suffix in (".mcap", ".db3"):
            tmp = Path(tempfile.mkdtemp(prefix=f".{p.name}.", dir=p.parent if str(p.parent) else "."))
            target = tmp / "bag"
        plugin = StoragePlugin.MCAP if suffix == ".mcap" else StoragePlugin.SQLITE3
        writer = Writer2(target, version=9, storage_plugin=plugin)
    try:
        conns: dict[tuple[str, str], Any] = {}
        with writer:
            for topic, time_ns, payload in records:
                if isinstance(payload, Mapping) and "poses" in payload:
                    msgtype, msg = POSE_ARRAY, _pose_array(store, ros1, payload)
                else:
                    hdr = getattr(payload, "header", None)
                    fid = hdr["frame_id"] if isinstance(hdr, Mapping) and hdr.get("frame_id") else frame_id
                    stamp = getattr(payload, "stamp_ns", None)
                    msgtype = POINTCLOUD2
                    msg = _pointcloud2(store, ros1, payload, fid, int(time_ns if stamp is None else stamp), opts)
                key = (topic, msgtype)
                if key not in conns:
                    conns[key] = writer.add_connection(topic, msgtype, typestore=store)
                raw = store.serialize_ros1(msg, msgtype) if ros1 else store.serialize_cdr(msg, msgtype)
                writer.write(conns[key], int(time_ns), raw)
        if tmp is not None:
            os.replace(next((tmp / "bag").glob(f"*{suffix}")), p)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return p
