"""``sensor_msgs/PointCloud2`` from ROS bags, without ROS: ROS 1 ``.bag``, ROS 2 folders, ``.db3``, ``.mcap``.

Read through the pure-Python ``rosbags`` package (the ``graspkit[ros]`` extra), imported only when a
bag is opened.  One message is decoded with a single :func:`numpy.frombuffer`-style strided view: a
structured dtype built from the message's ``PointField`` list, ``point_step`` (padding between
points), ``row_step`` (padding between rows) and ``is_bigendian``.

Fields of the returned :class:`BagCloud`, named as the PCD reader names them:

* ``x y z`` (FLOAT32 or FLOAT64) become ``points`` (N, 3) float64; organized clouds
  (``height > 1``) keep their grid and their NaN "no return" points;
* ``normal_x normal_y normal_z`` become one ``"normals"`` (N, 3) float64 field;
* a packed ``rgb`` / ``rgba`` of 4 bytes (FLOAT32 or UINT32, PCL's layout ``0xAARRGGBB``) becomes
  ``"rgb"`` (N, 3) uint8, and the alpha byte of ``rgba`` becomes ``"alpha"`` (N,) uint8;
* every other field keeps its name and dtype (native byte order), ``(N,)`` or ``(N, count)``.

The message header travels with the cloud: :attr:`BagCloud.frame_id`, :attr:`BagCloud.stamp_ns`
(the header stamp, nanoseconds) and :attr:`BagCloud.header` (the ROS-shaped dict that
:func:`graspkit.plan_grasps` copies into ``Grasps.info``).

References
----------
Thesis section 3.1 (input clouds); ROS ``sensor_msgs/PointCloud2`` and ``sensor_msgs/PointField``.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..errors import CloudFormatError, InvalidParameterError
from .types import Cloud

__all__ = [
    "BagCloud",
    "BAG_SUFFIXES",
    "POINTCLOUD2",
    "is_bag",
    "bag_topics",
    "read_bag_cloud",
    "iter_bag_clouds",
    "decode_pointcloud2",
]

#: File suffixes read as bags (a folder holding ``metadata.yaml`` is a ROS 2 bag too).
BAG_SUFFIXES = (".bag", ".db3", ".mcap")
#: The message type read, as rosbags names it.
POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"

#: ``sensor_msgs/PointField`` datatype constants -> NumPy type code.
_DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_PACKED_COLOUR = ("rgb", "rgba")
_NORMALS = ("normal_x", "normal_y", "normal_z")


@dataclass(repr=False)
class BagCloud(Cloud):
    """A :class:`~graspkit.cloud.types.Cloud` read from a bag, with its message header.

    Parameters
    ----------
    frame_id : str
        ``header.frame_id``: the frame the points (and so the planned grasps) are expressed in.
    stamp_ns : int
        ``header.stamp`` in nanoseconds since the epoch.
    topic : str
        The topic the message was read from.
    index : int
        Position of the message on its topic (0 = first).
    log_time_ns : int
        The time the bag recorded the message at (nanoseconds).
    """

    frame_id: str = ""
    stamp_ns: int = 0
    topic: str = ""
    index: int = 0
    log_time_ns: int = 0

    @property
    def header(self) -> dict[str, Any]:
        """``{"frame_id": str, "stamp": {"sec": int, "nanosec": int}}`` of the message."""
        return {"frame_id": self.frame_id, "stamp": stamp_dict(self.stamp_ns)}

    def __repr__(self) -> str:
        return f"{Cloud.__repr__(self)[:-1]}, topic {self.topic!r}[{self.index}], frame {self.frame_id!r})"


def stamp_dict(stamp_ns: int) -> dict[str, int]:
    """Nanoseconds as a ROS ``builtin_interfaces/Time`` dict ``{"sec", "nanosec"}``."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def is_bag(path: str | os.PathLike) -> bool:
    """True for a ``.bag`` / ``.db3`` / ``.mcap`` path or a folder holding ``metadata.yaml``."""
    p = Path(path)
    return p.suffix.lower() in BAG_SUFFIXES or (p.is_dir() and (p / "metadata.yaml").is_file())


# ---------------------------------------------------------------------------------------------
# opening a bag
# ---------------------------------------------------------------------------------------------
def _rosbags() -> Any:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise CloudFormatError(
            "reading ROS bags needs the rosbags package: pip install 'graspkit[ros]'"
        ) from None
    return rosbags


@contextmanager
def _open_bag(path: str | os.PathLike) -> Iterator[tuple[Any, bool, str]]:
    """Yield ``(reader, ros1, name)``; every rosbags failure becomes a CloudFormatError."""
    _rosbags()
    from rosbags.rosbag1 import Reader as Reader1
    from rosbags.rosbag2 import Reader as Reader2
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    p = Path(path)
    name = p.name or str(p)
    if not p.exists():
        raise FileNotFoundError(f"no such bag: {p}")
    suffix = p.suffix.lower()
    if p.is_dir():
        reader: Any = Reader2(p)
    elif suffix == ".bag":
        reader = Reader1(p)
    elif suffix == ".db3":
        reader = Sqlite3Reader(p)
    elif suffix == ".mcap":
        reader = McapReader(p)
    else:
        raise CloudFormatError(f"{name}: not a bag (expected {', '.join(BAG_SUFFIXES)} or a ROS 2 bag folder)")
    try:
        reader.open()
    except CloudFormatError:
        raise
    except Exception as exc:  # rosbags raises ReaderError, apsw errors, struct/EOF errors...
        raise CloudFormatError(f"{name}: not a readable ROS bag ({type(exc).__name__}: {exc})") from None
    try:
        yield reader, suffix == ".bag" and not p.is_dir(), name
    finally:
        try:
            reader.close()
        except Exception:  # closing a half-read file must not hide the real error
            pass


def _typestore(ros1: bool) -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)


def _cloud_connections(reader: Any) -> dict[str, list[Any]]:
    topics: dict[str, list[Any]] = {}
    for conn in reader.connections:
        if conn.msgtype == POINTCLOUD2:
            topics.setdefault(conn.topic, []).append(conn)
    return topics


def _pick_topic(topics: dict[str, list[Any]], topic: str | None, name: str, reader: Any) -> str:
    if topic is None:
        if len(topics) == 1:
            return next(iter(topics))
        if not topics:
            others = sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})
            raise CloudFormatError(f"{name}: no {POINTCLOUD2} topic in the bag (it has: {others or 'no topics'})")
        raise CloudFormatError(f"{name}: {len(topics)} PointCloud2 topics, pass topic= one of {sorted(topics)}")
    if topic not in topics:
        raise CloudFormatError(f"{name}: no PointCloud2 topic {topic!r}; the cloud topics are {sorted(topics)}")
    return topic


def bag_topics(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The PointCloud2 topics of a bag, with their message counts and frame_ids.

    Parameters
    ----------
    path : str or path-like
        A ROS 1 ``.bag``, a ROS 2 bag folder, a ``.db3`` or an ``.mcap`` file.

    Returns
    -------
    list of dict
        One ``{"topic", "count", "frame_ids", "width", "height"}`` per cloud topic, sorted by
        topic; ``frame_ids`` and the grid size are those of the first message.

    Raises
    ------
    CloudFormatError
        Not a readable bag.
    """
    with _open_bag(path) as (reader, ros1, name):
        topics = _cloud_connections(reader)
        store = _typestore(ros1)
        rows = []
        for topic in sorted(topics):
            conns = topics[topic]
            count = sum(int(c.msgcount) for c in conns)
            frame_ids: list[str] = []
            width = height = 0
            for _, _, raw in reader.messages(connections=conns):
                msg = _deserialize(store, raw, ros1, name, topic)
                frame_ids, width, height = [msg.header.frame_id], int(msg.width), int(msg.height)
                break
            rows.append({"topic": topic, "count": count, "frame_ids": frame_ids, "width": width, "height": height})
        return rows


def _deserialize(store: Any, raw: bytes, ros1: bool, name: str, topic: str) -> Any:
    try:
        if ros1:
            return store.deserialize_ros1(raw, POINTCLOUD2)
        return store.deserialize_cdr(raw, POINTCLOUD2)
    except Exception as exc:
        raise CloudFormatError(f"{name}: a message on {topic} is not a valid PointCloud2 ({type(exc).__name__}: {exc})") from None


def iter_bag_clouds(path: str | os.PathLike, topic: str | None = None, *, only: int | None = None) -> Iterator[BagCloud]:
    """Every PointCloud2 message of one topic, decoded, in recording order.

    Parameters
    ----------
    path : str or path-like
        The bag (see :func:`bag_topics`).
    topic : str, optional
        The cloud topic; None picks the only PointCloud2 topic.
    only : int, optional
        Decode only the message of this index (the others are skipped undecoded).

    Yields
    ------
    BagCloud
        One cloud per message, with ``index`` counting from 0.

    Raises
    ------
    CloudFormatError
        No (or an ambiguous) cloud topic, a truncated bag or a malformed message.
    """
    with _open_bag(path) as (reader, ros1, name):
        topics = _cloud_connections(reader)
        chosen = _pick_topic(topics, topic, name, reader)
        store = _typestore(ros1)
        try:
            for i, (_, log_ns, raw) in enumerate(reader.messages(connections=topics[chosen])):
                if only is not None and i != only:
                    continue
                msg = _deserialize(store, raw, ros1, name, chosen)
                yield _to_cloud(msg, name, chosen, i, int(log_ns))
                if only is not None:
                    return
        except CloudFormatError:
            raise
        except Exception as exc:  # a chunk cut short, a bad index...
            raise CloudFormatError(f"{name}: the bag is truncated or corrupt ({type(exc).__name__}: {exc})") from None


def read_bag_cloud(path: str | os.PathLike, topic: str | None = None, index: int = 0) -> BagCloud:
    """Read one PointCloud2 message of a bag as a :class:`BagCloud`.

    Parameters
    ----------
    path : str or path-like
        A ROS 1 ``.bag``, a ROS 2 bag folder, a ``.db3`` or an ``.mcap`` file.
    topic : str, optional
        The cloud topic; None picks the only PointCloud2 topic (or raises, naming them).
    index : int
        Which message of the topic, from 0; negative counts from the end.

    Returns
    -------
    BagCloud
        Points in metres in ``frame_id``; see the module docstring for the fields.

    Raises
    ------
    CloudFormatError
        No cloud topic, an unknown or ambiguous topic, a truncated bag, a malformed message.
    InvalidParameterError
        ``index`` outside the topic's messages.
    """
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
        raise InvalidParameterError(f"index must be an integer message number, got {index!r}")
    index = asked = int(index)
    count = None
    if index < 0:
        rows = {r["topic"]: r["count"] for r in bag_topics(path)}
        count = rows.get(topic, None) if topic is not None else (next(iter(rows.values())) if len(rows) == 1 else None)
        if count is not None:
            index += count
    for cloud in iter_bag_clouds(path, topic, only=max(index, 0)):  # raises the topic errors
        if index >= 0:
            return cloud
    if count is None:
        rows = {r["topic"]: r["count"] for r in bag_topics(path)}
        count = rows[topic] if topic is not None else next(iter(rows.values()))
    total = count
    raise InvalidParameterError(f"index {asked} is out of range: the topic has {total} message(s) (valid {-total}..{total - 1})")


# ---------------------------------------------------------------------------------------------
# decoding one message
# ---------------------------------------------------------------------------------------------
def _layout(msg: Any, name: str) -> tuple[np.dtype, dict[str, tuple[int, int]]]:
    """Structured dtype of one point and ``{field: (datatype, count)}``, checked against point_step."""
    order = ">" if msg.is_bigendian else "<"
    step = int(msg.point_step)
    names, formats, offsets = [], [], []
    kinds: dict[str, tuple[int, int]] = {}
    for f in msg.fields:
        if f.datatype not in _DATATYPES:
            raise CloudFormatError(f"{name}: field {f.name!r} has datatype {f.datatype} (valid: 1..8, INT8..FLOAT64)")
        count = max(int(f.count), 1)
        base = np.dtype(order + _DATATYPES[f.datatype])
        if f.offset + base.itemsize * count > step:
            raise CloudFormatError(
                f"{name}: field {f.name!r} ({_DATATYPES[f.datatype]} x {count} at offset {f.offset}) "
                f"runs past point_step {step} bytes"
            )
        if f.name in kinds or not f.name:
            continue  # PCL pads with unnamed fields; a repeated name keeps its first copy
        names.append(f.name)
        formats.append((base, (count,)) if count > 1 else base)
        offsets.append(int(f.offset))
        kinds[f.name] = (int(f.datatype), count)
    try:
        dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    except ValueError as exc:  # overlapping fields
        raise CloudFormatError(f"{name}: the PointField layout is invalid ({exc})") from None
    return dtype, kinds


def decode_pointcloud2(msg: Any, name: str = "message") -> tuple[np.ndarray, dict[str, np.ndarray], int, int]:
    """Decode a deserialized ``sensor_msgs/PointCloud2`` into arrays, vectorised.

    Parameters
    ----------
    msg : PointCloud2-like
        Anything with ``height width fields is_bigendian point_step row_step data``.
    name : str
        What to call the source in error messages.

    Returns
    -------
    points : (N, 3) float64
    fields : dict of str to (N,) or (N, k) arrays
    width, height : int

    Raises
    ------
    CloudFormatError
        Missing x/y/z, x/y/z that are not FLOAT32/FLOAT64, fields past ``point_step``, a
        ``row_step`` shorter than a row, or data shorter than ``row_step * height``.
    """
    width, height = int(msg.width), int(msg.height)
    dtype, kinds = _layout(msg, name)
    missing = [a for a in "xyz" if a not in kinds]
    if missing:
        raise CloudFormatError(f"{name}: PointCloud2 has no field(s) {missing} (it has {list(kinds)})")
    for a in "xyz":
        if kinds[a] not in ((7, 1), (8, 1)):
            raise CloudFormatError(f"{name}: field {a!r} must be one FLOAT32 or FLOAT64, got datatype {kinds[a][0]} x {kinds[a][1]}")
    step, row_step = int(msg.point_step), int(msg.row_step)
    if row_step < width * step:
        raise CloudFormatError(f"{name}: row_step {row_step} is shorter than width x point_step = {width * step} bytes")
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    need = row_step * (height - 1) + width * step if height and width else 0
    if data.size < need:
        raise CloudFormatError(
            f"{name}: data has {data.size} bytes, a {width} x {height} cloud of row_step {row_step} needs {need}"
        )
    grid = np.ndarray((height, width), dtype=dtype, buffer=data.data, strides=(row_step, step))
    pts = grid.reshape(-1) if grid.flags.c_contiguous else grid.copy().reshape(-1)
    n = width * height
    points = np.stack([pts[a].astype(np.float64) for a in "xyz"], axis=1) if n else np.zeros((0, 3))
    fields: dict[str, np.ndarray] = {}
    if all(k in kinds and kinds[k][1] == 1 for k in _NORMALS):
        fields["normals"] = np.stack([pts[k].astype(np.float64) for k in _NORMALS], axis=1)
    for fname in pts.dtype.names:
        if fname in "xyz" or (fname in _NORMALS and "normals" in fields):
            continue
        col = pts[fname]
        if fname in _PACKED_COLOUR and kinds[fname][1] == 1 and col.dtype.itemsize == 4 and "rgb" not in fields:
            bits = col.view(np.dtype("u4").newbyteorder(col.dtype.byteorder)).astype("<u4")
            bgra = bits.view(np.uint8).reshape(n, 4)
            fields["rgb"] = np.ascontiguousarray(bgra[:, 2::-1])
            if fname == "rgba":
                fields["alpha"] = bgra[:, 3].copy()
            continue
        key = fname if fname not in fields else f"{fname}_raw"
        fields[key] = np.ascontiguousarray(col.astype(col.dtype.newbyteorder("=")))
    return points, fields, width, height


def _to_cloud(msg: Any, name: str, topic: str, index: int, log_ns: int) -> BagCloud:
    points, fields, width, height = decode_pointcloud2(msg, f"{name} {topic}[{index}]")
    if width == 1 or height == 1:  # as the PCD reader: a one-row grid is a list of points
        width, height = len(points), 1
    stamp = msg.header.stamp
    return BagCloud(points, fields, width, height, frame_id=str(msg.header.frame_id),
                    stamp_ns=int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), topic=topic,
                    index=index, log_time_ns=log_ns)
