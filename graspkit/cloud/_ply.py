"""PLY vertex-cloud reader and writer (ascii, binary little and big endian).

Private: use :func:`graspkit.cloud.io.read_cloud` / :func:`~graspkit.cloud.io.write_cloud`.
Only the ``vertex`` element is read; faces and other elements are skipped.  graspkit writes the
grid size of organized clouds and the viewpoint as ``obj_info`` lines, which other readers ignore.

References
----------
Thesis section 3.1 (input clouds of the planners).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import CloudFormatError, InvalidParameterError
from ._pcd import check_viewpoint, strict_int, warn_extra_rows

__all__ = ["parse_ply", "encode_ply", "PLY_ENCODINGS"]

PLY_ENCODINGS = ("ascii", "binary", "binary_little_endian")

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
          "f4": "float", "f8": "double"}
_END_RE = re.compile(rb"^end_header[ \t]*\r?\n", re.MULTILINE)
_MAX_HEADER = 1 << 20
_GROUP_RE = re.compile(r"^(.+)_(\d+)$")


@dataclass
class _Element:
    name: str
    count: int
    props: list[tuple[str, str]] = field(default_factory=list)  # (name, numpy type) of scalars
    has_list: bool = False


def _fail(fname: str, msg: str) -> CloudFormatError:
    return CloudFormatError(f"{fname}: {msg}")


def _parse_header(raw: bytes, fname: str):
    if not raw.startswith(b"ply"):
        raise _fail(fname, "not a PLY file (it does not start with 'ply')")
    m = _END_RE.search(raw, 0, _MAX_HEADER)
    if m is None:
        raise _fail(fname, "no 'end_header' line in the PLY header")
    try:
        lines = raw[: m.start()].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise _fail(fname, "the PLY header is not ASCII text") from None
    fmt = None
    elements: list[_Element] = []
    info: dict[str, list[str]] = {}
    for line in lines[1:]:
        tok = line.split()
        if not tok or tok[0] == "comment":
            continue
        if tok[0] == "format":
            if len(tok) < 2 or tok[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise _fail(fname, f"unsupported PLY format line {line.strip()!r} "
                            "(valid: ascii, binary_little_endian, binary_big_endian)")
            fmt = tok[1]
        elif tok[0] == "obj_info":
            if len(tok) >= 2:
                info[tok[1]] = tok[2:]
        elif tok[0] == "element":
            if len(tok) != 3:
                raise _fail(fname, f"bad PLY element line {line.strip()!r}")
            count = strict_int(fname, f"element {tok[1]!r} count", tok[2])
            if count < 0:
                raise _fail(fname, f"element {tok[1]!r} has a negative count {count}")
            elements.append(_Element(tok[1], count))
        elif tok[0] == "property":
            if not elements:
                raise _fail(fname, f"PLY property before any element: {line.strip()!r}")
            el = elements[-1]
            if len(tok) >= 2 and tok[1] == "list":
                if len(tok) != 5 or tok[2] not in _TYPES or tok[3] not in _TYPES:
                    raise _fail(fname, f"bad PLY list property line {line.strip()!r}")
                el.has_list = True
            elif len(tok) == 3:
                if tok[1] not in _TYPES:
                    raise _fail(fname, f"unknown PLY property type {tok[1]!r} for {tok[2]!r} "
                                f"(valid: {', '.join(sorted(_TYPES))})")
                if any(p[0] == tok[2] for p in el.props):
                    raise _fail(fname, f"property {tok[2]!r} appears twice in element {el.name!r}")
                el.props.append((tok[2], _TYPES[tok[1]]))
            else:
                raise _fail(fname, f"bad PLY property line {line.strip()!r}")
        else:
            raise _fail(fname, f"unknown PLY header line {line.strip()[:60]!r}")
    if fmt is None:
        raise _fail(fname, "the PLY header has no 'format' line")
    return fmt, elements, info, m.end()


def _line_ends(body: bytes) -> np.ndarray:
    """Offsets of the newlines of ``body`` (vectorised)."""
    return np.flatnonzero(np.frombuffer(body, dtype=np.uint8) == 10)


def parse_ply(raw: bytes, fname: str) -> dict:
    """Decode PLY bytes into ``points``, ``fields``, ``width``, ``height``, ``viewpoint``."""
    fmt, elements, info, start = _parse_header(raw, fname)
    idx = next((i for i, e in enumerate(elements) if e.name == "vertex"), None)
    if idx is None:
        raise _fail(fname, "the PLY has no 'vertex' element")
    vertex = elements[idx]
    if vertex.has_list:
        raise _fail(fname, "list properties in the 'vertex' element are not supported")
    names = [p[0] for p in vertex.props]
    for axis in "xyz":
        if axis not in names:
            raise _fail(fname, f"the PLY vertex element has no {axis!r} property (properties: {' '.join(names)})")
    n = vertex.count
    body = raw[start:]
    if fmt == "ascii":
        before = sum(e.count for e in elements[:idx])
        if before or idx + 1 < len(elements):  # other elements' lines around: cut the vertex rows out
            ends = _line_ends(body)
            if body and body[-1:] != b"\n":
                ends = np.append(ends, len(body) - 1)
            if before + n > len(ends):
                raise _fail(fname, f"element vertex says {n} but the data has {max(len(ends) - before, 0)} rows")
            lo = int(ends[before - 1]) + 1 if before else 0
            hi = int(ends[before + n - 1]) + 1 if n else lo
            body = body[lo:hi]
        try:
            text = body.decode("ascii")
        except UnicodeDecodeError as exc:
            raise _fail(fname, f"the ASCII data holds a non-text byte at data offset {exc.start}") from None
        ncols = len(vertex.props)
        values = _ascii_values(text, fname)
        if values.size > n * ncols and idx + 1 == len(elements):
            # as the PCD reader: read the first n rows, warn about the rest
            ends = _line_ends(body)
            if len(ends) >= n:
                first = _ascii_values(text[: int(ends[n - 1]) + 1] if n else "", fname)
                if first.size == n * ncols:
                    warn_extra_rows(fname, "element vertex", n, values.size / ncols)
                    values = first
        if values.size != n * ncols:
            rows = values.size / ncols
            raise _fail(fname, f"element vertex says {n} but the data has {rows:g} rows "
                        f"({values.size} values, {ncols} per row)")
        table = values.reshape(n, ncols)
        cols = {}
        with np.errstate(over="ignore", invalid="ignore"):
            for j, (name, typ) in enumerate(vertex.props):
                col = table[:, j]
                if typ[0] in "iu":
                    info_t = np.iinfo(typ)
                    if n and (not np.isfinite(col).all() or (col != np.round(col)).any()
                              or col.min() < info_t.min or col.max() > info_t.max):
                        raise _fail(fname, f"property {name!r} ({_NAMES[typ]}) holds values that are not "
                                    f"integers in [{info_t.min}, {info_t.max}]")
                cols[name] = col.astype(typ)
    else:
        order = "<" if fmt == "binary_little_endian" else ">"
        offset = 0
        for e in elements[:idx]:
            if e.has_list:
                raise _fail(fname, f"element {e.name!r} with list properties before 'vertex' is not supported")
            offset += e.count * sum(np.dtype(t).itemsize for _, t in e.props)
        dtype = np.dtype([(f"p{j}", order + t) for j, (_, t) in enumerate(vertex.props)])
        need = offset + n * dtype.itemsize
        if need > len(body):
            have = max(len(body) - offset, 0) // dtype.itemsize
            raise _fail(fname, f"element vertex says {n} but the data has {have} rows "
                        f"(the file is {need - len(body)} bytes short)")
        if idx + 1 == len(elements) and len(body) - need >= dtype.itemsize > 0:
            warn_extra_rows(fname, "element vertex", n, (len(body) - offset) // dtype.itemsize)
        arr = np.frombuffer(body, dtype=dtype, count=n, offset=offset)
        cols = {name: arr[f"p{j}"].astype(np.dtype(t)) for j, (name, t) in enumerate(vertex.props)}
    return _to_cloud_dict(cols, n, info, fname)


def _ascii_values(text: str, fname: str) -> np.ndarray:
    try:
        return np.fromstring(text, dtype=np.float64, sep=" ")
    except ValueError:
        bad = next((t for t in text.split() if not _is_number(t)), "?")
        raise _fail(fname, f"the vertex data has a bad value {bad[:40]!r}") from None


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def _to_cloud_dict(cols: dict[str, np.ndarray], n: int, info: dict[str, list[str]], fname: str) -> dict:
    points = np.stack([cols.pop(a) for a in "xyz"], axis=1).astype(np.float64)
    fields: dict[str, np.ndarray] = {}
    if all(k in cols for k in ("nx", "ny", "nz")):
        fields["normals"] = np.stack([cols.pop(k) for k in ("nx", "ny", "nz")], axis=1).astype(np.float64)
    for prefix in ("", "diffuse_"):
        keys = [prefix + c for c in ("red", "green", "blue")]
        if "rgb" not in fields and all(k in cols for k in keys):
            rgb = np.stack([cols.pop(k) for k in keys], axis=1)
            if rgb.dtype.kind == "f":  # float colours in 0..1
                rgb = np.round(np.clip(np.nan_to_num(rgb), 0, 1) * 255)
            fields["rgb"] = np.clip(rgb, 0, 255).astype(np.uint8)
    # graspkit writes (N, k) fields as name_0 .. name_{k-1}: group them back
    groups: dict[str, list[str]] = {}
    for name in cols:
        m = _GROUP_RE.match(name)
        if m:
            groups.setdefault(m.group(1), []).append(name)
    for base, members in groups.items():
        if base in cols or base in fields or len(members) < 2:
            continue
        if members == [f"{base}_{i}" for i in range(len(members))] and len({cols[k].dtype for k in members}) == 1:
            fields[base] = np.stack([cols.pop(k) for k in members], axis=1)
    for name, col in cols.items():
        fields[name if name not in fields else f"{name}_raw"] = col
    width, height = n, 1
    grid = info.get("graspkit_grid")
    if grid is not None:
        if len(grid) != 2:
            raise _fail(fname, f"obj_info graspkit_grid {' '.join(grid)!r} is not two integers")
        w, h = (strict_int(fname, "obj_info graspkit_grid", v) for v in grid)
        if w * h != n or w < 0 or h < 0:
            raise _fail(fname, f"obj_info graspkit_grid {w} x {h} does not match {n} vertices")
        width, height = w, h
    viewpoint = np.array([0, 0, 0, 1, 0, 0, 0], dtype=np.float64)
    if "graspkit_viewpoint" in info:
        try:
            vp = np.array([float(v) for v in info["graspkit_viewpoint"]])
        except ValueError:
            vp = np.zeros(0)
        viewpoint = check_viewpoint(fname, vp, "obj_info graspkit_viewpoint")
    return {"points": points, "fields": fields, "width": width, "height": height, "viewpoint": viewpoint}


def _ply_type(dtype: np.dtype, name: str) -> str:
    dtype = np.dtype(dtype)
    if dtype.kind == "b":
        return "u1"
    key = f"{dtype.kind}{dtype.itemsize}"
    if key == "f2":
        return "f4"
    if key not in _NAMES:
        raise CloudFormatError(f"field {name!r} has dtype {dtype}, which PLY cannot store "
                               "(valid: int8..int32, uint8..uint32, float32, float64)")
    return key


def encode_ply(cloud, encoding: str, coords_dtype: np.dtype) -> list[bytes]:
    """The byte chunks (header, data) of a PLY file of ``cloud``."""
    if encoding not in PLY_ENCODINGS:
        raise InvalidParameterError(f"encoding {encoding!r} is not valid for .ply (valid: {', '.join(PLY_ENCODINGS)})")
    n = len(cloud)
    ct = _ply_type(coords_dtype, "points")
    props: list[tuple[str, str, np.ndarray]] = [(a, ct, cloud.points[:, j]) for j, a in enumerate("xyz")]
    fields = dict(cloud.fields)
    normals = fields.pop("normals", None)
    if normals is not None:
        normals = np.asarray(normals).reshape(n, -1)
        if normals.shape[1] != 3:
            raise CloudFormatError(f"field 'normals' must have shape (N, 3), got {normals.shape}")
        props += [(k, ct, normals[:, j]) for j, k in enumerate(("nx", "ny", "nz"))]
    rgb = fields.pop("rgb", None)
    if rgb is not None:
        from ._pcd import _as_uint8

        rgb = np.asarray(rgb)
        if rgb.shape != (n, 3):
            raise CloudFormatError(f"field 'rgb' must be (N, 3) uint8 colours, got shape {rgb.shape}")
        rgb = _as_uint8(rgb, "rgb")
        props += [(k, "u1", rgb[:, j]) for j, k in enumerate(("red", "green", "blue"))]
    for name, arr in fields.items():
        if not name or any(ch.isspace() for ch in name) or not name.isprintable():
            raise CloudFormatError(f"field name {name!r} cannot be a PLY property name (no spaces)")
        arr = np.asarray(arr)
        if arr.ndim > 2:
            raise CloudFormatError(f"field {name!r} has shape {arr.shape}; PLY stores (N,) or (N, k) fields")
        t = _ply_type(arr.dtype, name)
        if arr.ndim == 2:
            props += [(f"{name}_{j}", t, arr[:, j]) for j in range(arr.shape[1])]
        else:
            props.append((name, t, arr))
    lines = ["ply", f"format {'ascii' if encoding == 'ascii' else 'binary_little_endian'} 1.0",
             "comment written by graspkit"]
    if cloud.is_organized:
        lines.append(f"obj_info graspkit_grid {cloud.width} {cloud.height}")
    if not np.array_equal(cloud.viewpoint, [0, 0, 0, 1, 0, 0, 0]):
        lines.append("obj_info graspkit_viewpoint " + " ".join(f"{v:.17g}" for v in cloud.viewpoint))
    lines.append(f"element vertex {n}")
    lines += [f"property {_NAMES[t]} {name}" for name, t, _ in props]
    lines.append("end_header")
    header = ("\n".join(lines) + "\n").encode("ascii")
    if encoding == "ascii":
        if n == 0:
            return [header]
        fmts = ["%.9g" if t == "f4" else "%.17g" if t == "f8" else "%d" for _, t, _ in props]
        table = np.empty((n, len(props)), dtype=object)
        for j, (_, t, col) in enumerate(props):
            table[:, j] = np.asarray(col).astype(t)
        row = " ".join(fmts) + "\n"
        return [header, ((row * n) % tuple(table.ravel().tolist())).encode("ascii")]
    rec = np.empty(n, dtype=[(f"p{j}", "<" + t) for j, (_, t, _) in enumerate(props)])
    for j, (_, t, col) in enumerate(props):
        rec[f"p{j}"] = np.asarray(col).astype(t)
    return [header, rec.tobytes()]
