"""Point-cloud files (PCD, PLY, NumPy) and depth-image back-projection.

>>> import graspkit
>>> cloud = graspkit.read_cloud("scene.pcd")                       # doctest: +SKIP
>>> graspkit.write_cloud("scene.ply", cloud, encoding="ascii")      # doctest: +SKIP

Formats, chosen by the file suffix (or, for another suffix, by the file's first bytes):

* ``.pcd``: PCD v0.7 (also PCL's v.7 files without a ``VERSION`` line), ``DATA ascii``,
  ``binary`` and ``binary_compressed`` (LZF).  Any FIELDS/SIZE/TYPE/COUNT; padding ``_`` is
  skipped.
* ``.ply``: the ``vertex`` element of ascii, binary_little_endian and binary_big_endian files.
* ``.npy``: an ``(N, 3)`` or organized ``(H, W, 3)`` array; ``.npz``: ``points`` plus one array
  per field (and optional ``width``, ``height``, ``viewpoint``).  Both load without pickle.

Field names in a :class:`~graspkit.cloud.types.Cloud` read from a file:

* ``normal_x normal_y normal_z`` (PCD) or ``nx ny nz`` (PLY) become one ``"normals"`` (N, 3)
  float64 field;
* packed ``rgb``/``rgba`` (PCD) or ``red green blue`` (PLY) become ``"rgb"`` (N, 3) uint8, and the
  alpha byte of ``rgba`` (or PLY ``alpha``) becomes ``"alpha"`` (N,) uint8;
* every other field keeps its name and stored dtype, ``(N,)`` for ``COUNT 1`` or ``(N, COUNT)``.

A file whose grid is ``1 x N`` or ``N x 1`` is read as unorganized (``width = N``, ``height = 1``).

Errors: a truncated, corrupt or unsupported file raises
:class:`~graspkit.errors.CloudFormatError` naming the file and what is wrong.  Every reader
checks what the path is before it reads: anything but a regular file of at most
:data:`MAX_FILE_BYTES` (a directory, ``/dev/zero``, a FIFO...) raises ``CloudFormatError`` at once.
A path that cannot be opened raises the usual :class:`OSError` (``FileNotFoundError`` for a
missing file).  Readers keep the coordinates as written (NaN and ``inf`` included); the
planners' entry (:func:`~graspkit.cloud.types.as_cloud`) applies the finiteness policy.

References
----------
Thesis section 3.1 (input clouds) and section 4.1 (the ARC'17 RGB-D capture).
"""

from __future__ import annotations

import os
import struct
import zipfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import CloudFormatError, GraspkitError, InvalidParameterError
from ._fileio import MAX_FILE_BYTES, atomic_savez, atomic_write, atomic_write_bytes, open_regular, read_regular
from .types import Cloud, PointsLike, as_cloud

__all__ = [
    "atomic_savez",
    "atomic_write_bytes",
    "read_cloud",
    "write_cloud",
    "cloud_from_depth",
    "read_depth_image",
    "ENCODINGS",
    "MAX_FILE_BYTES",
]

#: Valid ``encoding`` values of :func:`write_cloud` per suffix (the first is the default).
ENCODINGS = {
    ".pcd": ("binary", "ascii", "binary_compressed"),
    ".ply": ("binary", "ascii", "binary_little_endian"),
    ".npy": ("binary",),
    ".npz": ("binary", "compressed"),
}

_COORD_DTYPES = ("float32", "float64")


# ---------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------
def _sniff(raw: bytes) -> str | None:
    head = raw[:256].lstrip()
    if raw.startswith(b"ply"):
        return ".ply"
    if raw.startswith(b"\x93NUMPY"):
        return ".npy"
    if raw.startswith(b"PK"):
        return ".npz"
    if head.startswith((b"# .PCD", b"VERSION", b"FIELDS")):
        return ".pcd"
    return None


def read_cloud(path: str | os.PathLike, topic: str | None = None, index: int = 0) -> Cloud:
    """Read a point cloud from a PCD, PLY, ``.npy`` or ``.npz`` file, or a ROS bag.

    Parameters
    ----------
    path : str or path-like
        The file.  Its suffix picks the format; an unknown suffix is resolved from the content.
        ``.bag``, ``.db3``, ``.mcap`` and folders holding ``metadata.yaml`` are ROS bags, read
        by :func:`graspkit.cloud._bag.read_bag_cloud` (a ``BagCloud`` with ``frame_id`` and
        ``stamp_ns``; see docs/ros.md).
    topic : str, optional
        Bags only: the ``sensor_msgs/PointCloud2`` topic (None: the only one in the bag).
    index : int
        Bags only: which message of the topic, from 0.

    Returns
    -------
    Cloud
        ``points`` (N, 3) float64 in the file's units (metres by convention), NaN kept for the
        "no return" pixels of organized clouds; named ``fields`` (see the module docstring);
        ``width``/``height``; ``viewpoint`` (PCD ``VIEWPOINT``, ``tx ty tz qw qx qy qz``).

    Raises
    ------
    CloudFormatError
        A truncated, corrupt or unsupported file (the message names the file and the problem),
        or a path that is not a regular file of at most :data:`MAX_FILE_BYTES` (a directory, a
        FIFO, a device), checked before anything is read.
    FileNotFoundError
        The file does not exist (other :class:`OSError` for unreadable paths).

    Notes
    -----
    The suffix picks the reader from ``_READERS`` (one entry per format, ``reader(path, name)``);
    each reader checks the path itself, so a format stored as a folder can add its own entry.

    References
    ----------
    Thesis section 3.1.
    """
    p = Path(path)
    from . import _bag  # ROS bags (docs/ros.md): dispatched before the file formats

    if _bag.is_bag(p):
        return _bag.read_bag_cloud(p, topic, index)
    if topic is not None or index != 0:
        raise InvalidParameterError(f"topic= and index= apply to ROS bags; {p.name or p} is not one")
    fname = p.name or str(p)
    reader = _READERS.get(p.suffix.lower())
    if reader is not None:
        return reader(p, fname)
    raw = read_regular(p, fname)
    sniffed = _sniff(raw)
    if sniffed is None:
        raise CloudFormatError(f"{fname}: unsupported file type {p.suffix.lower() or '(no suffix)'!r} "
                               f"(supported: {', '.join(_READERS)})")
    if sniffed in (".pcd", ".ply"):
        return _parse_text_format(raw, sniffed, fname)
    return _READERS[sniffed](p, fname)


def _read_pcd(p: Path, fname: str) -> Cloud:
    return _parse_text_format(read_regular(p, fname), ".pcd", fname)


def _read_ply(p: Path, fname: str) -> Cloud:
    return _parse_text_format(read_regular(p, fname), ".ply", fname)


def _parse_text_format(raw: bytes, suffix: str, fname: str) -> Cloud:
    from . import _pcd, _ply

    parse = _pcd.parse_pcd if suffix == ".pcd" else _ply.parse_ply
    try:
        with np.errstate(all="ignore"):  # e.g. signalling-NaN bit patterns in float32 data
            d = parse(raw, fname)
    except CloudFormatError:
        raise
    except (GraspkitError, ValueError, TypeError, IndexError, KeyError, OverflowError, MemoryError,
            struct.error) as exc:
        # Safety net: every specific check above names the problem; anything that still slips
        # through is a malformed file too, and callers rely on one exception type.
        raise CloudFormatError(f"{fname}: malformed {suffix[1:].upper()} file ({type(exc).__name__}: {exc})") from None
    return _make_cloud(d, fname)


def _make_cloud(d: dict[str, Any], fname: str) -> Cloud:
    points, fields = d["points"], d["fields"]
    width, height = int(d["width"]), int(d["height"])
    if width == 1 or height == 1:  # a 1-pixel-wide "grid" is just a list of points
        width, height = len(points), 1
    try:
        return Cloud(points, fields, width, height, d["viewpoint"])
    except GraspkitError as exc:
        raise CloudFormatError(f"{fname}: {exc}") from None


def _check_npy_array(arr: np.ndarray, fname: str, what: str) -> None:
    if arr.dtype.kind not in "biuf" or arr.dtype.fields is not None:
        raise CloudFormatError(f"{fname}: {what} must be a numeric array, got dtype {arr.dtype}")


def _load_npy_stream(fh: Any, size: int, fname: str, what: str) -> np.ndarray:
    """One ``.npy`` array from an open binary stream of ``size`` bytes, without pickle.

    The header is checked (numeric dtype, data size within ``size``) before the data is
    allocated, so a corrupt header cannot ask for a huge array.
    """
    fmt = np.lib.format
    try:
        major, _ = fmt.read_magic(fh)
        read_header = fmt.read_array_header_1_0 if major == 1 else fmt.read_array_header_2_0
        shape, fortran, dtype = read_header(fh)
        if dtype.hasobject or dtype.kind not in "biuf" or dtype.fields is not None:
            raise CloudFormatError(f"{fname}: {what} must be a numeric array, got dtype {dtype}")
        count = int(np.prod(shape, dtype=object)) if shape else 1
        if count * dtype.itemsize > size:
            raise CloudFormatError(f"{fname}: {what} of shape {shape} needs {count * dtype.itemsize} bytes, "
                                   f"the file holds {size}")
        data = fh.read(count * dtype.itemsize)
        if len(data) != count * dtype.itemsize:
            raise CloudFormatError(f"{fname}: {what} is truncated")
        arr = np.frombuffer(data, dtype=dtype, count=count)
        return arr.reshape(shape[::-1]).T.copy() if fortran else arr.reshape(shape).copy()
    except CloudFormatError:
        raise
    except Exception as exc:  # numpy's header parser raises ValueError, SyntaxError, TokenError...
        raise CloudFormatError(f"{fname}: {what} is not a readable .npy array ({type(exc).__name__}: {exc})") from None


def _read_npy(p: Path, fname: str) -> Cloud:
    fh, size = open_regular(p, fname)
    with fh:
        arr = _load_npy_stream(fh, size, fname, "the array")
    return _cloud_from_arrays(arr, {}, fname)


def _cloud_from_arrays(pts: np.ndarray, fields: dict[str, np.ndarray], fname: str,
                       width: int | None = None, height: int | None = None,
                       viewpoint: np.ndarray | None = None) -> Cloud:
    if pts.ndim == 3 and pts.shape[2] == 3:
        h, w = pts.shape[:2]
        pts = pts.reshape(-1, 3)
        fields = {k: v.reshape((h * w,) + v.shape[2:]) if v.shape[:2] == (h, w) else v for k, v in fields.items()}
        width, height = w, h
    elif pts.ndim != 2 or pts.shape[1] != 3:
        hint = " (transposed? (3, N) given)" if pts.ndim == 2 and pts.shape[0] == 3 else ""
        raise CloudFormatError(f"{fname}: points must have shape (N, 3) or (H, W, 3), got {pts.shape}{hint}")
    n = len(pts)
    if width is None or height is None or width * height != n:
        width, height = n, 1
    d = {"points": pts.astype(np.float64), "fields": fields, "width": width, "height": height,
         "viewpoint": viewpoint if viewpoint is not None else np.array([0, 0, 0, 1, 0, 0, 0], float)}
    return _make_cloud(d, fname)


def _read_npz(p: Path, fname: str) -> Cloud:
    arrays: dict[str, np.ndarray] = {}
    fh, _ = open_regular(p, fname)
    with fh:
        try:
            with zipfile.ZipFile(fh) as zf:
                for info in zf.infolist():
                    key = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
                    with zf.open(info) as member:
                        arrays[key] = _load_npy_stream(member, info.file_size, fname, f"array {key!r}")
        except CloudFormatError:
            raise
        except Exception as exc:  # zipfile raises BadZipFile, zlib.error, EOFError, NotImplementedError...
            raise CloudFormatError(f"{fname}: not a readable .npz archive ({type(exc).__name__}: {exc})") from None
    if "points" not in arrays:
        raise CloudFormatError(f"{fname}: a .npz cloud needs a 'points' array (it has {sorted(arrays)})")
    pts = arrays.pop("points")
    _check_npy_array(pts, fname, "'points'")
    meta: dict[str, Any] = {}
    for key in ("width", "height"):
        if key in arrays and arrays[key].shape == () and arrays[key].dtype.kind in "iu":
            meta[key] = int(arrays.pop(key))
    vp = arrays.pop("viewpoint", None)
    if vp is not None:
        if vp.shape != (7,) or vp.dtype.kind not in "iuf" or not np.isfinite(vp).all():
            raise CloudFormatError(f"{fname}: 'viewpoint' must be 7 finite numbers, got shape {vp.shape}")
        from ._pcd import check_viewpoint

        check_viewpoint(fname, vp.astype(np.float64), "'viewpoint'")
    for k, v in arrays.items():
        _check_npy_array(v, fname, f"field {k!r}")
    return _cloud_from_arrays(pts, arrays, fname, meta.get("width"), meta.get("height"), vp)


#: Reader of each file suffix: ``reader(path, file_name) -> Cloud``.  A new format adds one entry.
_READERS: dict[str, Callable[[Path, str], Cloud]] = {
    ".pcd": _read_pcd,
    ".ply": _read_ply,
    ".npy": _read_npy,
    ".npz": _read_npz,
}


# ---------------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------------
def write_cloud(
    path: str | os.PathLike,
    cloud: PointsLike,
    encoding: str | None = None,
    *,
    coords_dtype: str | np.dtype = "float32",
) -> Path:
    """Write a point cloud to a PCD, PLY, ``.npy`` or ``.npz`` file, atomically.

    Parameters
    ----------
    path : str or path-like
        Target file; its suffix (``.pcd``, ``.ply``, ``.npy``, ``.npz``) picks the format.
    cloud : Cloud, (N, 3) array-like, Open3D or trimesh cloud
        Points in metres, with fields if it is a Cloud (see the module docstring for the names).
    encoding : str, optional
        ``.pcd``: ``"binary"`` (default), ``"ascii"`` or ``"binary_compressed"``;
        ``.ply``: ``"binary"`` (default, little endian) or ``"ascii"``;
        ``.npz``: ``"binary"`` (default) or ``"compressed"``; ``.npy``: ``"binary"``.
    coords_dtype : {"float32", "float64"}
        Storage type of x, y, z and normals in PCD/PLY (float32 is what PCL and Open3D write;
        float64 round-trips exactly).  ``.npy``/``.npz`` always store float64.

    Returns
    -------
    Path
        The written file.  It is written to a temporary file in the same directory, fsynced and
        renamed onto ``path``; if anything fails, ``path`` keeps its previous content.

    Raises
    ------
    InvalidParameterError
        An ``encoding`` or ``coords_dtype`` that the format does not have.
    CloudFormatError
        An unsupported suffix, or a field the format cannot store.

    References
    ----------
    Thesis section 3.1.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in ENCODINGS:
        raise CloudFormatError(f"{p.name}: cannot write file type {suffix or '(no suffix)'!r} "
                               f"(supported: {', '.join(ENCODINGS)})")
    if encoding is None:
        encoding = ENCODINGS[suffix][0]
    if not isinstance(encoding, str) or encoding.lower() not in ENCODINGS[suffix]:
        raise InvalidParameterError(
            f"encoding {encoding!r} is not valid for {suffix} (valid: {', '.join(ENCODINGS[suffix])})"
        )
    encoding = encoding.lower()
    try:
        cdt = np.dtype(coords_dtype)
    except TypeError:
        cdt = None
    if cdt is None or cdt.name not in _COORD_DTYPES:
        raise InvalidParameterError(f"coords_dtype must be one of {_COORD_DTYPES}, got {coords_dtype!r}")
    c = as_cloud(cloud, name="cloud")
    if suffix == ".pcd":
        from ._pcd import encode_pcd

        chunks = encode_pcd(c, encoding, cdt)
    elif suffix == ".ply":
        from ._ply import encode_ply

        chunks = encode_ply(c, encoding, cdt)
    else:
        chunks = [_encode_numpy(c, suffix, encoding)]
    atomic_write(p, chunks)
    return p


def _encode_numpy(c: Cloud, suffix: str, encoding: str) -> bytes:
    import io as _io

    buf = _io.BytesIO()
    pts = c.grid() if c.is_organized else c.points
    if suffix == ".npy":
        np.save(buf, pts, allow_pickle=False)
        return buf.getvalue()
    reserved = {"points", "width", "height", "viewpoint"}
    clash = reserved & set(c.fields)
    if clash:
        raise CloudFormatError(f"field name(s) {sorted(clash)} are reserved in a .npz cloud")
    arrays: dict[str, np.ndarray] = {}
    for k, v in c.fields.items():
        v = np.asarray(v)
        if v.dtype.kind not in "biuf":
            raise CloudFormatError(f"field {k!r} has dtype {v.dtype}, which a .npz cloud cannot store without pickle")
        arrays[k] = v
    save = np.savez_compressed if encoding == "compressed" else np.savez
    save(buf, points=c.points, width=np.int64(c.width), height=np.int64(c.height),
         viewpoint=c.viewpoint, **arrays)
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------
# depth images
# ---------------------------------------------------------------------------------------------
def read_depth_image(path: str | os.PathLike) -> np.ndarray:
    """Read a depth image: a 16-bit (or 8/32-bit) single-channel PNG/TIFF, or a ``.npy`` array.

    Parameters
    ----------
    path : str or path-like
        The image.  PNG and other raster formats are decoded with Pillow; ``.npy`` is loaded
        without pickle.

    Returns
    -------
    (H, W) ndarray
        Raw depth values as stored (``uint16`` for 16-bit PNG), to be scaled by the capture's
        ``depth_scale`` in :func:`cloud_from_depth`.

    Raises
    ------
    CloudFormatError
        Not a single-channel image, or an unreadable file.

    References
    ----------
    Thesis section 4.1 (the RGB-D capture).
    """
    p = Path(path)
    fname = p.name
    fh, size = open_regular(p, fname)  # FileNotFoundError, or CloudFormatError for a non-file
    if p.suffix.lower() == ".npy":
        with fh:
            arr = _load_npy_stream(fh, size, fname, "the depth image")
    else:
        # Pillow: a maintained PNG/TIFF decoder (zlib, filters, 16-bit big-endian samples).
        from PIL import Image

        try:
            with fh, Image.open(fh) as img:
                img.load()
                mode = img.mode
                if mode not in ("I;16", "I;16B", "I;16L", "I", "L", "F"):
                    raise CloudFormatError(f"{fname}: a depth image must have one channel, got mode {mode!r}")
                arr = np.array(img)
        except CloudFormatError:
            raise
        except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
            raise CloudFormatError(f"{fname}: not a readable image ({exc})") from None
        if mode == "I" and arr.size and arr.min() >= 0 and arr.max() <= 0xFFFF:
            arr = arr.astype(np.uint16)  # older Pillow opens 16-bit PNGs as 32-bit "I"
    if arr.ndim != 2 or arr.dtype.kind not in "uif":
        raise CloudFormatError(f"{fname}: a depth image must be a numeric (H, W) array, got {arr.dtype} {arr.shape}")
    return arr


def _check_intrinsics(K: Any) -> np.ndarray:
    try:
        K = np.asarray(K, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"K must be a 3x3 numeric camera matrix, got {K!r}") from None
    if K.shape != (3, 3) or not np.isfinite(K).all():
        raise InvalidParameterError(f"K must be a finite 3x3 camera matrix, got shape {K.shape}")
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise InvalidParameterError(f"K focal lengths fx={K[0, 0]}, fy={K[1, 1]} must be > 0 (pixels)")
    if abs(K[1, 0]) > 1e-9 or np.abs(K[2] - [0, 0, 1]).max() > 1e-9:
        raise InvalidParameterError(
            f"K must be upper triangular [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got rows {K[1].tolist()}, {K[2].tolist()}"
        )
    return K


def cloud_from_depth(
    depth: Any,
    K: Any,
    depth_scale: float | None = None,
    cam2world: Any = None,
    *,
    color: Any = None,
) -> Cloud:
    """Back-project a depth image into an organized point cloud.

    Pixel ``(v, u)`` (row, column) with depth ``z = depth[v, u] * depth_scale`` becomes the camera
    point ``((u - cx - s (v - cy) / fy) z / fx, (v - cy) z / fy, z)`` (pinhole model, z forward).

    Parameters
    ----------
    depth : (H, W) uint16/int or float array, or a path
        Depth image.  0 and non-finite values mean "no return" and give NaN points.  A path is
        read with :func:`read_depth_image`.
    K : (3, 3) float
        Camera matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    depth_scale : float, optional
        Metres per depth unit (the ARC'17 SR300 capture: ``1e-4``; Kinect/RealSense millimetres:
        ``1e-3``).  Defaults to 1 for float depth (already metres); required for integer depth.
    cam2world : (4, 4) float, optional
        Camera-to-world rigid transform; points are returned in world coordinates if given, and
        the cloud's ``viewpoint`` is the camera pose.
    color : (H, W, 3) uint8, optional
        A registered colour image, stored as the ``"rgb"`` field.

    Returns
    -------
    Cloud
        Organized, ``width = W``, ``height = H``, ``H * W`` points (NaN where invalid), metres.

    Raises
    ------
    InvalidParameterError
        Bad depth shape/dtype, K, depth_scale or colour image.
    InvalidPoseError
        ``cam2world`` that is not a rigid transform.

    References
    ----------
    Thesis section 4.1 (RGB-D capture of the ARC'17 bins).
    """
    from ..transforms import check_pose, quat_wxyz_from_matrix

    if isinstance(depth, (str, os.PathLike)):
        depth = read_depth_image(depth)
    d = np.asarray(depth)
    if d.ndim != 2 or d.dtype.kind not in "uif" or 0 in d.shape:
        raise InvalidParameterError(f"depth must be a non-empty numeric (H, W) image, got {d.dtype} {d.shape}")
    if depth_scale is None:
        if d.dtype.kind != "f":
            raise InvalidParameterError(
                f"integer depth ({d.dtype}) needs depth_scale in metres per unit, e.g. 1e-3 for "
                "millimetres or 1e-4 for the ARC'17 capture"
            )
        depth_scale = 1.0
    try:
        scale = float(depth_scale)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"depth_scale must be a positive number, got {depth_scale!r}") from None
    if not np.isfinite(scale) or scale <= 0:
        raise InvalidParameterError(f"depth_scale must be a finite number > 0 (metres per unit), got {depth_scale!r}")
    K = _check_intrinsics(K)
    h, w = d.shape
    z = d.astype(np.float64) * scale
    z[~np.isfinite(z) | (z <= 0)] = np.nan
    fx, s, cx, fy, cy = K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2]
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    yn = (v - cy) / fy
    xn = (u - cx - s * yn) / fx
    pts = np.stack([xn * z, yn * z, z], axis=-1).reshape(-1, 3)
    viewpoint = np.array([0, 0, 0, 1, 0, 0, 0], dtype=np.float64)
    if cam2world is not None:
        T = check_pose(cam2world, name="cam2world")
        if T.shape != (4, 4):
            raise InvalidParameterError(f"cam2world must be one 4x4 transform, got shape {T.shape}")
        pts = pts @ T[:3, :3].T + T[:3, 3]
        viewpoint = np.concatenate([T[:3, 3], quat_wxyz_from_matrix(T[:3, :3])])
    fields: dict[str, np.ndarray] = {}
    if color is not None:
        rgb = np.asarray(color)
        if rgb.shape != (h, w, 3) or rgb.dtype != np.uint8:
            raise InvalidParameterError(f"color must be a ({h}, {w}, 3) uint8 image, got {rgb.dtype} {rgb.shape}")
        fields["rgb"] = rgb.reshape(-1, 3).copy()
    return Cloud(pts, fields, width=w, height=h, viewpoint=viewpoint)
