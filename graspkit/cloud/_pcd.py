"""PCD v0.7 (and headers without a ``VERSION`` line, as PCL's v.7 files) reader and writer.

Private: use :func:`graspkit.cloud.io.read_cloud` / :func:`~graspkit.cloud.io.write_cloud`.

The layout follows PCL's ``pcd_io``:

* ``DATA ascii``: one point per line, fields in header order, ``COUNT`` values each.
* ``DATA binary``: ``POINTS`` rows of the packed fields ("array of structures"), little endian.
* ``DATA binary_compressed``: ``uint32`` compressed size, ``uint32`` uncompressed size, then one LZF
  block of the fields stored column-wise ("structure of arrays": every point's ``x``, then every
  point's ``y``, ...).

References
----------
Thesis section 3.1 (the vision pipeline hands PCL clouds to the planners).
"""

from __future__ import annotations

import re
import struct
import warnings
from dataclasses import dataclass

import numpy as np

# python-lzf is a C binding of liblzf, the codec PCL itself links for binary_compressed; a
# hand-written LZF decoder in Python would be a per-byte loop, orders of magnitude slower, and a
# new place for out-of-bounds bugs on corrupt input.
import lzf

from ..errors import CloudFormatError, ExtraDataWarning, InvalidParameterError

__all__ = ["parse_pcd", "encode_pcd", "PCD_ENCODINGS"]

PCD_ENCODINGS = ("ascii", "binary", "binary_compressed")

#: (TYPE, SIZE) -> little-endian numpy dtype string.
_TYPES = {
    ("F", 2): "<f2", ("F", 4): "<f4", ("F", 8): "<f8",
    ("U", 1): "u1", ("U", 2): "<u2", ("U", 4): "<u4", ("U", 8): "<u8",
    ("I", 1): "i1", ("I", 2): "<i2", ("I", 4): "<i4", ("I", 8): "<i8",
}
_KINDS = {"f": "F", "u": "U", "i": "I", "b": "U"}

#: Longest header we look for the DATA line in.
_MAX_HEADER = 1 << 20
#: LZF emits at least 3 bytes per 264 output bytes (its longest back reference), so a valid block
#: never expands more than ~88x; anything claiming more is corrupt (and not worth allocating).
_LZF_MAX_RATIO = 100

_INT_RE = re.compile(r"^-?[0-9]+$")
_DATA_RE = re.compile(rb"^[ \t]*DATA[ \t]+([^\r\n]*)\r?\n", re.MULTILINE)
_PACKED_COLOUR = ("rgb", "rgba")


@dataclass
class _Field:
    name: str
    type: str
    size: int
    count: int

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(_TYPES[(self.type, self.size)])

    @property
    def nbytes(self) -> int:
        return self.size * self.count


@dataclass
class _Header:
    fields: list[_Field]
    width: int
    height: int
    points: int
    viewpoint: np.ndarray
    data: str
    data_start: int


def _fail(fname: str, msg: str) -> CloudFormatError:
    return CloudFormatError(f"{fname}: {msg}")


def strict_int(fname: str, key: str, v: str) -> int:
    """A header integer: ASCII digits with an optional ``-`` only (no ``+``, ``_`` or spaces)."""
    if not _INT_RE.match(v):
        raise _fail(fname, f"{key} value {v!r} is not an integer (plain decimal digits expected)")
    return int(v)


def warn_extra_rows(fname: str, what: str, n: int, rows: float) -> None:
    """The one warning of PCD and PLY readers for data rows beyond the header's count."""
    warnings.warn(f"{fname}: {what} says {n} but the data has {rows:g} rows; the rows after the "
                  f"first {n} are ignored", ExtraDataWarning, stacklevel=4)


def check_viewpoint(fname: str, vp: np.ndarray, what: str = "VIEWPOINT") -> np.ndarray:
    """A ``tx ty tz qw qx qy qz`` viewpoint: 7 finite numbers with a non-zero quaternion."""
    if vp.shape != (7,) or not np.isfinite(vp).all():
        raise _fail(fname, f"{what} must be 7 finite numbers (tx ty tz qw qx qy qz), got {vp.size}")
    norm = float(np.linalg.norm(vp[3:]))
    if norm < 1e-6:
        raise _fail(fname, f"{what} quaternion qw qx qy qz = {' '.join(f'{v:g}' for v in vp[3:])} has "
                    "norm 0; a rotation needs a unit quaternion (identity: 1 0 0 0)")
    return vp


def _ints(fname: str, key: str, values: list[str], *, minimum: int = 0) -> list[int]:
    out = []
    for v in values:
        i = strict_int(fname, key, v)
        if i < minimum:
            raise _fail(fname, f"{key} value {i} must be >= {minimum}")
        out.append(i)
    return out


def _parse_header(raw: bytes, fname: str) -> _Header:
    m = _DATA_RE.search(raw, 0, _MAX_HEADER)
    if m is None:
        raise _fail(fname, "no 'DATA ascii|binary|binary_compressed' line in the PCD header")
    try:
        text = raw[: m.start()].decode("ascii")
        data_kind = m.group(1).decode("ascii").strip().lower()
    except UnicodeDecodeError:
        raise _fail(fname, "the PCD header is not ASCII text") from None
    if data_kind not in PCD_ENCODINGS:
        raise _fail(fname, f"unsupported DATA {data_kind!r} (valid: {', '.join(PCD_ENCODINGS)})")
    entries: dict[str, list[str]] = {}
    for line in text.splitlines():
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        key = tokens[0].upper()
        if key == "COLUMNS":  # PCD v0.5 name of FIELDS
            key = "FIELDS"
        if key not in {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS"}:
            continue  # as PCL: lines with other keys are ignored
        if key in entries:
            raise _fail(fname, f"the PCD header has two {key} lines")
        entries[key] = tokens[1:]

    names = entries.get("FIELDS")
    if not names:
        raise _fail(fname, "the PCD header has no FIELDS line")
    nf = len(names)
    sizes = _ints(fname, "SIZE", entries.get("SIZE", ["4"] * nf), minimum=1)
    types = [t.upper() for t in entries.get("TYPE", ["F"] * nf)]
    counts = _ints(fname, "COUNT", entries.get("COUNT", ["1"] * nf), minimum=1)
    for key, vals in (("SIZE", sizes), ("TYPE", types), ("COUNT", counts)):
        if len(vals) != nf:
            raise _fail(fname, f"{key} has {len(vals)} entries but FIELDS has {nf} ({' '.join(names)})")
    fields = []
    seen = set()
    for name, size, typ, count in zip(names, sizes, types, counts):
        if typ not in ("F", "U", "I"):
            raise _fail(fname, f"unknown TYPE {typ!r} for field {name!r} (valid: F, U, I)")
        if (typ, size) not in _TYPES:
            valid = sorted(s for t, s in _TYPES if t == typ)
            raise _fail(fname, f"SIZE {size} is not valid for TYPE {typ} of field {name!r} (valid: {valid})")
        if name != "_":
            if name in seen:
                raise _fail(fname, f"field {name!r} appears twice in FIELDS")
            seen.add(name)
        fields.append(_Field(name, typ, size, count))
    for axis in "xyz":
        if axis not in seen:
            raise _fail(fname, f"the PCD has no {axis!r} field (fields: {' '.join(names)})")
    for f in fields:
        if f.name in "xyz" and f.count != 1:
            raise _fail(fname, f"field {f.name!r} has COUNT {f.count}; x, y, z must have COUNT 1")

    def single(key: str) -> int | None:
        if key not in entries:
            return None
        vals = _ints(fname, key, entries[key])
        if len(vals) != 1:
            raise _fail(fname, f"{key} must hold one integer, got {' '.join(entries[key])!r}")
        return vals[0]

    width, height, points = single("WIDTH"), single("HEIGHT"), single("POINTS")
    if width is None and height is not None:
        raise _fail(fname, f"the PCD header has HEIGHT {height} but no WIDTH line (PCD needs WIDTH "
                    "with HEIGHT)")
    if height is None:
        height = 1
    if width is None:
        if points is None:
            raise _fail(fname, "the PCD header has neither WIDTH nor POINTS")
        width, height = points, 1
    if points is None:
        points = width * height
    if width * height != points:
        raise _fail(fname, f"WIDTH x HEIGHT = {width} x {height} = {width * height} but POINTS says {points}")

    viewpoint = np.array([0, 0, 0, 1, 0, 0, 0], dtype=np.float64)
    if "VIEWPOINT" in entries:
        try:
            vp = np.array([float(v) for v in entries["VIEWPOINT"]], dtype=np.float64)
        except ValueError:
            raise _fail(fname, f"VIEWPOINT {' '.join(entries['VIEWPOINT'])!r} is not 7 numbers") from None
        viewpoint = check_viewpoint(fname, vp)
    return _Header(fields, width, height, points, viewpoint, data_kind, m.end())


# ---------------------------------------------------------------------------------------------
# decoding
# ---------------------------------------------------------------------------------------------
def _decode_ascii(raw: bytes, h: _Header, fname: str) -> list[np.ndarray]:
    """Columns (one ``(N, count)`` array per field, pads included) of an ASCII body."""
    body = raw[h.data_start:]
    try:
        text = body.decode("ascii").lstrip()
    except UnicodeDecodeError as exc:
        raise _fail(fname, f"the ASCII data holds a non-text byte at data offset {exc.start}") from None
    n = h.points
    with_pad = sum(f.count for f in h.fields)
    no_pad = sum(f.count for f in h.fields if f.name != "_")
    fields = h.fields
    if with_pad != no_pad:
        # PCL writes no values for "_" padding in ASCII, but reads files that have them: accept both.
        first = text.split("\n", 1)[0]
        if len(first.split()) != with_pad:
            fields = [f for f in h.fields if f.name != "_"]
    ncols = sum(f.count for f in fields)
    return _pad_back(_ascii_columns(text, fields, n, ncols, fname, cut=True), fields, h)


def _first_rows(text: str, n: int) -> str:
    """The first ``n`` lines of ``text`` (newlines found vectorised)."""
    ends = np.flatnonzero(np.frombuffer(text.encode("ascii"), dtype=np.uint8) == 10)
    if n == 0:
        return ""
    return text[: int(ends[n - 1]) + 1] if n <= len(ends) else text


def _ascii_columns(text: str, fields: list[_Field], n: int, ncols: int, fname: str, cut: bool) -> list[np.ndarray]:
    """Parse ASCII rows into one ``(n, count)`` array per field (packed colours as float64)."""
    exact_float = all(f.size <= 4 or f.type == "F" for f in fields)
    values: np.ndarray | None = None
    if exact_float:  # every value fits a float64 exactly: one C-level parse of the whole block
        try:
            values = np.fromstring(text, dtype=np.float64, sep=" ")
        except ValueError:
            values = None  # bad token: the slow path below says which
    if values is None:
        tokens = text.split()
        if len(tokens) > n * ncols and cut:
            return _more_rows(text, fields, n, ncols, fname, len(tokens))
        if len(tokens) != n * ncols:
            _count_error(text, len(tokens), n, ncols, fname)
        table = np.array(tokens, dtype=str).reshape(n, ncols) if n else np.zeros((0, ncols), str)
        cols, j = [], 0
        for f in fields:
            chunk = table[:, j : j + f.count]
            j += f.count
            try:
                with np.errstate(over="ignore", invalid="ignore"):
                    if f.type == "F" or (f.name in _PACKED_COLOUR and f.size == 4):
                        col = chunk.astype(np.float64)
                        cols.append(col if f.name in _PACKED_COLOUR else col.astype(f.dtype))
                    else:
                        cols.append(chunk.astype(f.dtype))
            except (ValueError, OverflowError):
                bad = _first_bad(chunk, f)
                raise _fail(fname, f"field {f.name!r} (TYPE {f.type} SIZE {f.size}) has a bad value {bad!r}") from None
        return cols
    if values.size > n * ncols and cut:
        return _more_rows(text, fields, n, ncols, fname, values.size)
    if values.size != n * ncols:
        _count_error(text, values.size, n, ncols, fname)
    table = values.reshape(n, ncols)
    cols, j = [], 0
    with np.errstate(over="ignore", invalid="ignore"):
        for f in fields:
            chunk = table[:, j : j + f.count]
            j += f.count
            if f.name in _PACKED_COLOUR and f.size == 4:
                cols.append(chunk)  # float64 kept: decoded as packed colour bits later
                continue
            if f.type == "F" or f.name == "_":
                cols.append(chunk.astype(f.dtype))
                continue
            info = np.iinfo(f.dtype)
            if chunk.size and (
                not np.isfinite(chunk).all()
                or (chunk != np.round(chunk)).any()
                or chunk.min() < info.min
                or chunk.max() > info.max
            ):
                raise _fail(
                    fname, f"field {f.name!r} (TYPE {f.type} SIZE {f.size}) holds values that are not "
                    f"integers in [{info.min}, {info.max}]"
                )
            cols.append(chunk.astype(f.dtype))
    return cols


def _more_rows(text: str, fields: list[_Field], n: int, ncols: int, fname: str,
               nvalues: int) -> list[np.ndarray]:
    # As PCL: read the POINTS first rows and ignore the rest (haf's pcd4..pcd9 have such rows).
    cols = _ascii_columns(_first_rows(text, n), fields, n, ncols, fname, cut=False)
    warn_extra_rows(fname, "POINTS", n, nvalues / ncols if ncols else 0)
    return cols


def _pad_back(cols: list[np.ndarray], fields: list[_Field], h: _Header) -> list[np.ndarray]:
    """Re-insert empty columns for pads that the ASCII data left out, to keep field order."""
    if len(fields) == len(h.fields):
        return cols
    it = iter(cols)
    return [np.zeros((h.points, 0)) if f.name == "_" else next(it) for f in h.fields]


def _first_bad(chunk: np.ndarray, f: _Field) -> str:
    for v in chunk.ravel():
        try:
            np.array([v]).astype(f.dtype if f.type != "F" else np.float64)
        except (ValueError, OverflowError):
            return str(v)[:40]
    return "?"


def _count_error(text: str, nvalues: int, n: int, ncols: int, fname: str) -> None:
    rows = sum(1 for ln in text.splitlines() if ln.strip())
    if nvalues == rows * ncols or nvalues % ncols == 0:
        raise _fail(fname, f"POINTS says {n} but the data has {nvalues // ncols} rows")
    raise _fail(
        fname, f"POINTS says {n} but the data has {rows} rows and {nvalues} values, "
        f"not {ncols} values per row"
    )


def _aos_dtype(fields: list[_Field]) -> tuple[np.dtype, list[int]]:
    names, formats, offsets, idx = [], [], [], []
    off = 0
    for i, f in enumerate(fields):
        if f.name != "_":
            names.append(f"f{i}")
            formats.append((f.dtype, (f.count,)))
            offsets.append(off)
            idx.append(i)
        off += f.nbytes
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": off}), idx


def _decode_binary(raw: bytes, h: _Header, fname: str) -> list[np.ndarray]:
    n = h.points
    row = sum(f.nbytes for f in h.fields)
    available = len(raw) - h.data_start
    if n * row > available:
        raise _fail(fname, f"POINTS says {n} but the data has {available // row} rows ({available} bytes of {row}-byte rows)")
    if available - n * row >= row:  # as PCL: read the POINTS first rows, ignore the rest
        warn_extra_rows(fname, "POINTS", n, available // row)
    dtype, idx = _aos_dtype(h.fields)
    arr = np.frombuffer(raw, dtype=dtype, count=n, offset=h.data_start)
    cols: list[np.ndarray] = [np.zeros((n, 0))] * len(h.fields)
    for name, i in zip(dtype.names, idx):
        cols[i] = arr[name].reshape(n, h.fields[i].count)
    return cols


def _decode_compressed(raw: bytes, h: _Header, fname: str) -> list[np.ndarray]:
    n = h.points
    start = h.data_start
    if len(raw) < start + 8:
        raise _fail(fname, "binary_compressed data is cut before its 8-byte size header")
    csize, usize = struct.unpack_from("<II", raw, start)
    with_pad = sum(f.nbytes for f in h.fields)
    no_pad = sum(f.nbytes for f in h.fields if f.name != "_")
    if usize not in (n * with_pad, n * no_pad):
        rows = usize / no_pad if no_pad else 0
        raise _fail(
            fname, f"POINTS says {n} but the compressed block holds {usize} bytes "
            f"({rows:g} rows of {no_pad} bytes)"
        )
    if start + 8 + csize > len(raw):
        raise _fail(fname, f"binary_compressed data is truncated: the block needs {csize} bytes, "
                    f"the file has {len(raw) - start - 8}")
    if usize > _LZF_MAX_RATIO * csize + 64:
        raise _fail(fname, f"LZF block is corrupt: {csize} bytes cannot expand to {usize}")
    if usize == 0:
        buf = b""
    else:
        try:
            buf = lzf.decompress(raw[start + 8 : start + 8 + csize], usize)
        except ValueError:
            buf = None
        if buf is None or len(buf) != usize:
            raise _fail(fname, f"LZF block is corrupt (it does not decompress to the {usize} bytes the header says)")
    pads_stored = with_pad != no_pad and usize == n * with_pad
    cols: list[np.ndarray] = []
    off = 0
    for f in h.fields:
        if f.name == "_":
            off += n * f.nbytes if pads_stored else 0
            cols.append(np.zeros((n, 0)))
            continue
        cols.append(np.frombuffer(buf, dtype=f.dtype, count=n * f.count, offset=off).reshape(n, f.count))
        off += n * f.nbytes
    return cols


def _colour_bits(col: np.ndarray, f: _Field, ascii_data: bool) -> np.ndarray:
    """``(N,)`` uint32 packed colour bits of an ``rgb``/``rgba`` column."""
    col = col.reshape(-1)
    if not ascii_data:
        return np.ascontiguousarray(col).view(np.uint32) if col.dtype.itemsize == 4 else col.astype(np.uint32)
    # PCL writes packed colours in ASCII as the uint32 bit pattern (even for TYPE F, since opaque
    # colours are NaN as floats); older writers printed the float.  Integers in [0, 2^32) are bits.
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(col).all()
        if finite and (col == np.round(col)).all() and (col.size == 0 or (col.min() >= 0 and col.max() < 2.0**32)):
            return col.astype(np.uint32)
        if f.type == "F":
            return col.astype(np.float32).view(np.uint32)
        return np.nan_to_num(col).astype(np.int64).astype(np.uint32)  # signed ints: two's complement


def parse_pcd(raw: bytes, fname: str) -> dict:
    """Decode PCD bytes into ``points``, ``fields``, ``width``, ``height``, ``viewpoint``."""
    h = _parse_header(raw, fname)
    if h.data == "ascii":
        cols = _decode_ascii(raw, h, fname)
    elif h.data == "binary":
        cols = _decode_binary(raw, h, fname)
    else:
        cols = _decode_compressed(raw, h, fname)
    n = h.points
    by_name = {f.name: (f, c) for f, c in zip(h.fields, cols) if f.name != "_"}
    points = np.empty((n, 3), dtype=np.float64)
    for j, axis in enumerate("xyz"):
        f, c = by_name.pop(axis)
        points[:, j] = c[:, 0]
    fields: dict[str, np.ndarray] = {}
    normal_names = ("normal_x", "normal_y", "normal_z")
    if all(k in by_name and by_name[k][0].count == 1 for k in normal_names):
        normals = np.empty((n, 3), dtype=np.float64)
        for j, k in enumerate(normal_names):
            f, c = by_name.pop(k)
            normals[:, j] = c[:, 0]
        fields["normals"] = normals
    for name, (f, c) in by_name.items():
        if name in _PACKED_COLOUR and f.count == 1 and f.size == 4 and "rgb" not in fields:
            bits = _colour_bits(c, f, h.data == "ascii")
            bgra = bits.astype("<u4").view(np.uint8).reshape(n, 4)
            fields["rgb"] = np.ascontiguousarray(bgra[:, 2::-1])
            if name == "rgba":
                fields["alpha"] = bgra[:, 3].copy()
            continue
        if name in ("rgb",) and f.count == 3 and f.type == "U" and f.size == 1 and "rgb" not in fields:
            fields["rgb"] = np.ascontiguousarray(c, dtype=np.uint8)
            continue
        key = name if name not in fields else f"{name}_raw"
        if c.dtype != f.dtype:  # an ASCII packed colour that was not decoded
            with np.errstate(over="ignore", invalid="ignore"):
                c = c.astype(f.dtype)
        fields[key] = c[:, 0].copy() if f.count == 1 else c.copy()  # own, writable memory
    return {"points": points, "fields": fields, "width": h.width, "height": h.height, "viewpoint": h.viewpoint}


# ---------------------------------------------------------------------------------------------
# encoding
# ---------------------------------------------------------------------------------------------
def _type_of(dtype: np.dtype, name: str) -> tuple[str, int]:
    if dtype.kind not in _KINDS:
        raise CloudFormatError(f"field {name!r} has dtype {dtype}, which PCD cannot store (use numbers)")
    if dtype.kind == "b":
        return "U", 1
    return _KINDS[dtype.kind], dtype.itemsize


def _columns(cloud, coords_dtype: np.dtype) -> list[tuple[str, str, int, np.ndarray]]:
    """``(name, TYPE, SIZE, (N, count) array)`` per PCD field of a Cloud."""
    n = len(cloud)
    ctype = _type_of(coords_dtype, "x")
    cols = [(axis, *ctype, cloud.points[:, j : j + 1].astype(coords_dtype)) for j, axis in enumerate("xyz")]
    fields = dict(cloud.fields)
    normals = fields.pop("normals", None)
    if normals is not None:
        normals = np.asarray(normals)
        if normals.shape != (n, 3):
            raise CloudFormatError(f"field 'normals' must have shape (N, 3), got {normals.shape}")
        cols += [(f"normal_{a}", *ctype, normals[:, j : j + 1].astype(coords_dtype)) for j, a in enumerate("xyz")]
    rgb = fields.pop("rgb", None)
    if rgb is not None:
        rgb = np.asarray(rgb)
        if rgb.shape != (n, 3):
            raise CloudFormatError(f"field 'rgb' must be (N, 3) uint8 colours, got shape {rgb.shape}")
        rgb = _as_uint8(rgb, "rgb")
        alpha = fields.pop("alpha", None)
        if alpha is not None and np.asarray(alpha).shape == (n,):
            a = _as_uint8(np.asarray(alpha), "alpha")
            name, typ = "rgba", "U"
        else:
            if alpha is not None:
                fields["alpha"] = alpha
            a = np.full(n, 255, np.uint8)  # PCL's PointXYZRGB default: opaque
            name, typ = "rgb", "F"
        bits = (a.astype(np.uint32) << 24) | (rgb[:, 0].astype(np.uint32) << 16) | (rgb[:, 1].astype(np.uint32) << 8) | rgb[:, 2]
        cols.append((name, typ, 4, bits.view(np.float32 if typ == "F" else np.uint32).reshape(n, 1)))
    for name, arr in fields.items():
        if not name or any(ch.isspace() for ch in name) or not name.isprintable():
            raise CloudFormatError(f"field name {name!r} cannot be a PCD field name (no spaces)")
        arr = np.asarray(arr)
        if arr.ndim > 2:
            raise CloudFormatError(f"field {name!r} has shape {arr.shape}; PCD stores (N,) or (N, k) fields")
        arr = arr.reshape(n, -1)
        if arr.shape[1] == 0:
            raise CloudFormatError(f"field {name!r} has no values per point")
        typ, size = _type_of(arr.dtype, name)
        if arr.dtype.kind == "b":
            arr = arr.astype(np.uint8)
        cols.append((name, typ, size, arr))
    return cols


def _as_uint8(arr: np.ndarray, name: str) -> np.ndarray:
    if arr.dtype == np.uint8:
        return arr
    if arr.dtype.kind == "f" and arr.size and np.nanmax(arr) <= 1.0:
        arr = np.round(np.nan_to_num(arr) * 255)
    if arr.dtype.kind not in "uif" or (arr.size and (np.nanmin(arr) < 0 or np.nanmax(arr) > 255)):
        raise CloudFormatError(f"field {name!r} must hold colours in 0..255 (or 0..1 floats)")
    return np.nan_to_num(arr).astype(np.uint8)


def encode_pcd(cloud, encoding: str, coords_dtype: np.dtype) -> list[bytes]:
    """The byte chunks (header, data) of a PCD file of ``cloud``."""
    if encoding not in PCD_ENCODINGS:
        raise InvalidParameterError(f"encoding {encoding!r} is not valid for .pcd (valid: {', '.join(PCD_ENCODINGS)})")
    n = len(cloud)
    cols = _columns(cloud, coords_dtype)
    vp = " ".join(f"{v:.17g}" for v in cloud.viewpoint)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\n"
        "VERSION 0.7\n"
        f"FIELDS {' '.join(c[0] for c in cols)}\n"
        f"SIZE {' '.join(str(c[2]) for c in cols)}\n"
        f"TYPE {' '.join(c[1] for c in cols)}\n"
        f"COUNT {' '.join(str(c[3].shape[1]) for c in cols)}\n"
        f"WIDTH {cloud.width}\nHEIGHT {cloud.height}\nVIEWPOINT {vp}\nPOINTS {n}\nDATA {encoding}\n"
    ).encode("ascii")
    dtypes = [np.dtype(_TYPES[(typ, size)]) for _, typ, size, _ in cols]
    if encoding == "ascii":
        return [header, _ascii_rows(cols, dtypes, n)]
    if encoding == "binary":
        rec = np.empty(n, dtype=[(f"f{i}", dt, (c[3].shape[1],)) for i, (dt, c) in enumerate(zip(dtypes, cols))])
        for i, (dt, c) in enumerate(zip(dtypes, cols)):
            rec[f"f{i}"] = c[3].astype(dt, copy=False)
        return [header, rec.tobytes()]
    soa = b"".join(np.ascontiguousarray(c[3], dtype=dt).tobytes() for dt, c in zip(dtypes, cols))
    if not soa:
        return [header, struct.pack("<II", 0, 0)]
    block = lzf.compress(soa, len(soa) + len(soa) // 16 + 64)
    if block is None:  # cannot happen within liblzf's documented worst case; keep the file valid anyway
        raise CloudFormatError("LZF compression failed to fit its worst-case bound")
    return [header, struct.pack("<II", len(block), len(soa)), block]


def _ascii_rows(cols, dtypes, n: int) -> bytes:
    """ASCII rows, formatted by one C-level ``%`` over all values (no per-point Python loop)."""
    fmts = []
    for (name, typ, size, arr), dt in zip(cols, dtypes):
        if name in _PACKED_COLOUR and size == 4:
            f = "%d"  # PCL writes packed colours as their uint32 bits
        elif typ == "F":
            f = "%.9g" if size <= 4 else "%.17g"
        else:
            f = "%d"
        fmts += [f] * arr.shape[1]
    if n == 0:
        return b""
    table = np.empty((n, len(fmts)), dtype=object)
    j = 0
    for (name, typ, size, arr), dt in zip(cols, dtypes):
        k = arr.shape[1]
        vals = arr.astype(dt, copy=False)
        if name in _PACKED_COLOUR and size == 4:
            vals = np.ascontiguousarray(vals).view(np.uint32)
        table[:, j : j + k] = vals
        j += k
    row = " ".join(fmts) + "\n"
    return ((row * n) % tuple(table.ravel().tolist())).encode("ascii")
