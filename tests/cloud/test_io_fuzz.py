"""Fuzz the point-cloud readers with mutated and truncated real files, and interrupt the writers.

A reader must either return a Cloud or raise CloudFormatError: never another exception type.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import graspkit.cloud._fileio as _fileio
from graspkit.cloud.io import read_cloud, write_cloud
from graspkit.cloud.types import Cloud
from graspkit.errors import CloudFormatError

#: The profile registered in tests/conftest.py: "fast" (seeded, 50 cases per test) unless
#: GRASPKIT_FUZZ=nightly (10,000 cases per test).
FUZZ = settings(settings.get_profile(os.environ.get("GRASPKIT_FUZZ", "fast")))


@pytest.fixture(scope="module")
def seeds(real_data, tmp_path_factory) -> dict[str, bytes]:
    """Small real files in every format and encoding (name -> bytes)."""
    out = tmp_path_factory.mktemp("seeds")
    pcd2 = real_data / "clouds" / "haf" / "pcd2.pcd"
    krylon = real_data / "clouds" / "gpd" / "krylon.pcd"
    files = {"pcd2_ascii.pcd": pcd2.read_bytes(), "krylon_ascii.pcd": krylon.read_bytes()}
    small = read_cloud(krylon).select(np.arange(300))
    small = small.with_fields(normals=np.tile([0.0, 0.0, 1.0], (300, 1)), label=np.arange(300, dtype=np.uint16))
    for enc in ("binary", "binary_compressed", "ascii"):
        write_cloud(out / f"k_{enc}.pcd", small, enc)
        files[f"krylon_{enc}_fields.pcd"] = (out / f"k_{enc}.pcd").read_bytes()
    for enc in ("ascii", "binary"):
        write_cloud(out / f"k_{enc}.ply", small, enc)
        files[f"krylon_{enc}.ply"] = (out / f"k_{enc}.ply").read_bytes()
    # test0.pcd's header (organized 640x480, label x y z rgba) with its compressed block cut to
    # a small organized cloud of the same layout
    organized = read_cloud(real_data / "clouds" / "pcl" / "test0.pcd")
    grid = Cloud(organized.grid()[200:212, 300:316].reshape(-1, 3),
                 {k: v.reshape((480, 640) + v.shape[1:])[200:212, 300:316].reshape((192,) + v.shape[1:])
                  for k, v in organized.fields.items()}, width=16, height=12)
    write_cloud(out / "t0.pcd", grid, "binary_compressed")
    files["test0_organized_compressed.pcd"] = (out / "t0.pcd").read_bytes()
    for suffix in (".npy", ".npz"):
        write_cloud(out / f"k{suffix}", small if suffix == ".npz" else small.points)
        files[f"krylon{suffix}"] = (out / f"k{suffix}").read_bytes()
    for name, raw in files.items():  # every seed is valid
        (out / name).write_bytes(raw)
        assert len(read_cloud(out / name)) > 0
    return files


def _check(tmp_path, name: str, raw: bytes) -> None:
    path = tmp_path / name
    path.write_bytes(raw)
    try:
        cloud = read_cloud(path)
    except CloudFormatError as exc:
        assert name in str(exc)  # the message names the file
        return
    assert isinstance(cloud, Cloud)
    assert cloud.points.shape == (len(cloud), 3)


def _split_header(raw: bytes, name: str) -> tuple[list[bytes], bytes]:
    marker = b"end_header\n" if name.endswith(".ply") else b"\nDATA "
    i = raw.index(marker)
    j = raw.index(b"\n", i + 1) + 1 if not name.endswith(".ply") else i + len(marker)
    return raw[:j].split(b"\n")[:-1], raw[j:]


TOKENS = st.sampled_from([b"0", b"1", b"-1", b"2", b"3", b"8", b"4294967297", b"99999999999999", b"1e9",
                          b"3.5", b"nan", b"Q", b"F", b"U", b"I", b"x", b"_", b"rgb", b"ascii", b"binary",
                          b"binary_compressed", b"list", b"uchar", b"double", b"", b"\xff", b"1_0", b"+5", b" 7"])

ALL_NAMES = st.sampled_from(["pcd2_ascii.pcd", "krylon_binary_fields.pcd", "krylon_binary_compressed_fields.pcd",
                             "krylon_ascii_fields.pcd", "krylon_ascii.ply", "krylon_binary.ply",
                             "test0_organized_compressed.pcd", "krylon.npy", "krylon.npz"])
NAMES = st.sampled_from(["pcd2_ascii.pcd", "krylon_ascii.pcd", "krylon_binary_fields.pcd",
                         "krylon_binary_compressed_fields.pcd", "krylon_ascii_fields.pcd", "krylon_ascii.ply",
                         "krylon_binary.ply", "test0_organized_compressed.pcd"])


@FUZZ
@given(name=NAMES, data=st.data())
def test_header_mutations(seeds, tmp_path, name, data):
    lines, body = _split_header(seeds[name], name)
    i = data.draw(st.integers(0, len(lines) - 1))
    op = data.draw(st.sampled_from(["drop", "duplicate", "swap", "value", "append", "key"]))
    if op == "drop":
        del lines[i]
    elif op == "duplicate":
        lines.insert(i, lines[i])
    elif op == "swap":
        j = data.draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "value":  # replace one token of the line
        tok = lines[i].split(b" ")
        k = data.draw(st.integers(0, len(tok) - 1))
        tok[k] = data.draw(TOKENS)
        lines[i] = b" ".join(tok)
    elif op == "append":
        lines[i] = lines[i] + b" " + data.draw(TOKENS)
    else:  # set a counting key to an interesting value
        key = data.draw(st.sampled_from([b"POINTS", b"WIDTH", b"HEIGHT", b"SIZE", b"TYPE", b"COUNT", b"DATA",
                                         b"element vertex", b"format"]))
        for j, line in enumerate(lines):
            if line.startswith(key):
                n = len(line.split()) - len(key.split())
                vals = [data.draw(TOKENS) for _ in range(max(n, 1))]
                lines[j] = key + b" " + b" ".join(vals)
    raw = b"\n".join(lines) + b"\n" + body
    _check(tmp_path, name, raw)


@FUZZ
@given(name=ALL_NAMES, data=st.data())
def test_byte_flips_and_insertions(seeds, tmp_path, name, data):
    raw = bytearray(seeds[name])
    for _ in range(data.draw(st.integers(1, 6))):
        # bias half of the edits into the first 600 bytes (header and data start)
        hi = len(raw) - 1 if data.draw(st.booleans()) else min(600, len(raw) - 1)
        pos = data.draw(st.integers(0, hi))
        op = data.draw(st.sampled_from(["flip", "set", "insert", "delete"]))
        if op == "flip":
            raw[pos] ^= 1 << data.draw(st.integers(0, 7))
        elif op == "set":
            raw[pos] = data.draw(st.integers(0, 255))
        elif op == "insert":
            raw[pos:pos] = data.draw(st.binary(min_size=1, max_size=8))
        else:
            del raw[pos : pos + data.draw(st.integers(1, 16))]
    _check(tmp_path, name, bytes(raw))


@FUZZ
@given(name=ALL_NAMES, data=st.data())
def test_truncation(seeds, tmp_path, name, data):
    raw = seeds[name]
    cut = data.draw(st.one_of(st.integers(0, len(raw)), st.integers(max(len(raw) - 64, 0), len(raw))))
    _check(tmp_path, name, raw[:cut])


@pytest.mark.parametrize("name", ["pcd2_ascii.pcd", "krylon_binary_fields.pcd",
                                  "krylon_binary_compressed_fields.pcd", "krylon_binary.ply"])
def test_truncated_files_name_the_problem(seeds, tmp_path, name):
    raw = seeds[name]
    path = tmp_path / name
    path.write_bytes(raw[: len(raw) - 200])
    with pytest.raises(CloudFormatError, match=r"(?i)says|truncated|short") as err:
        read_cloud(path)
    assert name in str(err.value)


def test_messages_for_classic_corruptions(seeds, tmp_path):
    raw = seeds["pcd2_ascii.pcd"]
    path = tmp_path / "c.pcd"
    cut = raw.split(b"\n")
    path.write_bytes(b"\n".join(cut[: 10 + 5000]) + b"\n")  # 88 rows missing
    with pytest.raises(CloudFormatError, match="POINTS says 5088 but the data has 5000 rows"):
        read_cloud(path)
    path.write_bytes(raw.replace(b"TYPE F F F", b"TYPE Q F F"))
    with pytest.raises(CloudFormatError, match="unknown TYPE 'Q' for field 'x'"):
        read_cloud(path)
    path.write_bytes(raw.replace(b"SIZE 4 4 4", b"SIZE 4 4 3"))
    with pytest.raises(CloudFormatError, match="SIZE 3 is not valid for TYPE F of field 'z'"):
        read_cloud(path)
    comp = bytearray(seeds["krylon_binary_compressed_fields.pcd"])
    start = comp.index(b"DATA binary_compressed\n") + len("DATA binary_compressed\n")
    comp[start + 8 : start + 40] = b"\xff" * 32
    path.write_bytes(bytes(comp))
    with pytest.raises(CloudFormatError, match="LZF block is corrupt"):
        read_cloud(path)


def test_huge_point_counts_are_refused_before_allocating(seeds, tmp_path):
    path = tmp_path / "huge.pcd"
    for name in ("krylon_binary_fields.pcd", "krylon_binary_compressed_fields.pcd", "pcd2_ascii.pcd"):
        raw = seeds[name]
        head, _, rest = raw.partition(b"\nWIDTH ")
        rest = rest.split(b"\n", 1)[1]
        rest = rest.replace(rest[rest.index(b"POINTS"):].split(b"\n", 1)[0], b"POINTS 4000000000000")
        path.write_bytes(head + b"\nWIDTH 4000000000000\n" + rest)
        with pytest.raises(CloudFormatError, match="POINTS says 4000000000000"):
            read_cloud(path)
    ply = seeds["krylon_binary.ply"].replace(b"element vertex 300", b"element vertex 4000000000000")
    path = tmp_path / "huge.ply"
    path.write_bytes(ply)
    with pytest.raises(CloudFormatError, match="4000000000000"):
        read_cloud(path)


# ---------------------------------------------------------------------------------------------
# interrupted writers
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix,encoding", [(".pcd", "ascii"), (".pcd", "binary"), (".pcd", "binary_compressed"),
                                             (".ply", "binary"), (".npz", "binary")])
@pytest.mark.parametrize("exc", [OSError("disk full"), KeyboardInterrupt()])
def test_interrupted_write_leaves_the_previous_file(tmp_path, monkeypatch, suffix, encoding, exc):
    target = tmp_path / f"cloud{suffix}"
    old = Cloud(np.eye(3))
    write_cloud(target, old, encoding)
    before = target.read_bytes()
    calls = []

    def failing_write(fh, chunk):
        calls.append(len(chunk))
        fh.write(chunk[: len(chunk) // 2])  # half the bytes reach the disk, then the failure
        raise exc

    monkeypatch.setattr(_fileio, "_write_chunk", failing_write)
    new = Cloud(np.random.default_rng(0).random((500, 3)))
    with pytest.raises(type(exc)):
        write_cloud(target, new, encoding)
    assert calls  # the write did start
    assert target.read_bytes() == before  # untouched
    np.testing.assert_array_equal(read_cloud(target).points, old.points)
    assert sorted(os.listdir(tmp_path)) == [target.name]  # no temporary left behind
    missing = tmp_path / f"never{suffix}"
    with pytest.raises(type(exc)):
        write_cloud(missing, new, encoding)
    assert not missing.exists() and sorted(os.listdir(tmp_path)) == [target.name]


def test_failed_rename_keeps_the_target(tmp_path, monkeypatch):
    target = tmp_path / "c.ply"
    write_cloud(target, np.eye(3))
    before = target.read_bytes()

    def broken_replace(src, dst):
        raise PermissionError("replace refused")

    monkeypatch.setattr(_fileio.os, "replace", broken_replace)
    with pytest.raises(PermissionError):
        write_cloud(target, np.ones((4, 3)))
    assert target.read_bytes() == before and os.listdir(tmp_path) == ["c.ply"]
