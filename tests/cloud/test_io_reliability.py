"""Regression tests of the reliability edges: input policy, special files, stale temporaries, headers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import graspkit
from graspkit.cloud import _fileio
from graspkit.cloud.io import read_cloud, read_depth_image, write_cloud
from graspkit.cloud.types import MAX_COORD_M, Cloud, as_cloud, as_points
from graspkit.errors import CloudFormatError, ExtraDataWarning, InvalidCloudError

METHODS = ("centroid", "cna", "haf", "agile", "clutter")
HEADER = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"


def _box(n: int = 400, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform([-0.03, -0.02, 0.0], [0.03, 0.02, 0.05], (n, 3))


def _ascii_pcd(path: Path, rows: list[str]) -> Path:
    path.write_text(HEADER + f"WIDTH {len(rows)}\nHEIGHT 1\nPOINTS {len(rows)}\nDATA ascii\n" + "\n".join(rows) + "\n")
    return path


# ---------------------------------------------------------------------------------------------
# one finiteness policy
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_inf_row_is_refused_alike_for_cloud_and_array_input(tmp_path, method):
    rows = [f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in _box()] + ["inf 0 0"]
    cloud = read_cloud(_ascii_pcd(tmp_path / "inf.pcd", rows))
    assert np.isinf(cloud.points).any()  # the reader keeps the data as written
    for given in (cloud, cloud.points, cloud.points.tolist()):
        with pytest.raises(InvalidCloudError, match=r"1 point\(s\) with infinite coordinates \(first: row 400"):
            graspkit.plan_grasps(given, method, rng=0)


def test_as_cloud_checks_a_cloud_like_an_array():
    pts = np.zeros((3, 3))
    pts[2] = [0.0, -np.inf, 0.0]
    with pytest.raises(InvalidCloudError, match="row 2"):
        as_cloud(Cloud(pts))
    with pytest.raises(InvalidCloudError, match="row 2"):
        as_cloud(pts)
    nan = np.zeros((4, 3))
    nan[1] = np.nan
    kept = Cloud(nan, width=2, height=2)
    assert as_cloud(kept) is kept  # NaN (no return) is kept in the organized grid
    assert as_points(kept).shape == (3, 3)  # and dropped by as_points


@pytest.mark.parametrize("value", [1e300, -2e5, MAX_COORD_M * 1.001])
def test_finite_extent_bound(value):
    pts = _box(50)
    pts[7, 1] = value
    for given in (pts, Cloud(pts)):
        with pytest.raises(InvalidCloudError, match=r"sanity bound \|coordinate\| <= 100000 m \(first: row 7"):
            graspkit.plan_grasps(given, "centroid")
    pts[7, 1] = MAX_COORD_M  # the bound itself is allowed (and warns of millimetres)
    with pytest.warns(graspkit.errors.UnitsWarning):
        assert as_points(pts).shape == (50, 3)


def test_ragged_cloud_field_is_a_graspkit_error():
    with pytest.raises(InvalidCloudError, match="field 'label' is not a rectangular array"):
        Cloud(np.zeros((2, 3)), {"label": [[1, 2], [3]]})


# ---------------------------------------------------------------------------------------------
# special files: checked before reading
# ---------------------------------------------------------------------------------------------
def _bounded(func, *args, timeout: float = 60.0):
    """Run ``func(*args)`` in a thread; fail (instead of hanging) if it does not return in time."""
    out: dict[str, BaseException | object] = {}

    def run():
        try:
            out["value"] = func(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread
            out["error"] = exc

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)
    assert not t.is_alive(), f"{func.__name__}{args} did not return within {timeout} s"
    if "error" in out:
        raise out["error"]  # type: ignore[misc]
    return out["value"]


@pytest.mark.parametrize("name", ["fifo.pcd", "fifo.ply", "fifo.npy", "fifo.npz", "fifo.xyz", "fifo.png"])
def test_fifo_raises_at_once(tmp_path, name):
    fifo = tmp_path / name
    os.mkfifo(fifo)
    reader = read_depth_image if name.endswith(".png") else read_cloud
    with pytest.raises(CloudFormatError, match=rf"{name}: is a FIFO"):
        _bounded(reader, fifo)


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
@pytest.mark.parametrize("reader", [read_cloud, read_depth_image])
def test_devices_raise_at_once(device, reader):
    with pytest.raises(CloudFormatError, match="is a character device"):
        _bounded(reader, device)


def test_symlinked_device_and_directory(tmp_path):
    (tmp_path / "zero.pcd").symlink_to("/dev/zero")
    with pytest.raises(CloudFormatError, match="zero.pcd: is a character device"):
        _bounded(read_cloud, tmp_path / "zero.pcd")
    (tmp_path / "scan.ply").mkdir()
    with pytest.raises(CloudFormatError, match="scan.ply: is a directory"):
        _bounded(read_cloud, tmp_path / "scan.ply")
    with pytest.raises(FileNotFoundError):
        read_cloud(tmp_path / "missing.pcd")


def test_size_bound(tmp_path, monkeypatch):
    p = write_cloud(tmp_path / "c.pcd", _box(20))
    monkeypatch.setattr(_fileio, "MAX_FILE_BYTES", 100)
    with pytest.raises(CloudFormatError, match=r"c.pcd: is \d+ bytes, larger than the 100-byte limit"):
        read_cloud(p)


# ---------------------------------------------------------------------------------------------
# temporary files of killed writes
# ---------------------------------------------------------------------------------------------
_KILLED_WRITER = """
import sys, time
import numpy as np
import graspkit.cloud._fileio as f
from graspkit.cloud.io import write_cloud

real = f._write_chunk
def slow(fh, chunk):
    if len(chunk) < 100000:  # the header
        return real(fh, chunk)
    real(fh, chunk[: len(chunk) // 2])
    fh.flush()
    print("writing", flush=True)
    time.sleep(600)
f._write_chunk = slow
write_cloud(sys.argv[1], np.random.default_rng(0).random((200000, 3)))
"""


def test_killed_write_leaves_a_temporary_that_the_next_write_removes(tmp_path):
    target = tmp_path / "big.pcd"
    write_cloud(target, _box(10))
    before = target.read_bytes()
    env = dict(os.environ, PYTHONPATH=str(Path(graspkit.__file__).parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER, str(target)], stdout=subprocess.PIPE,
                            env=env, text=True)
    try:
        assert proc.stdout.readline().strip() == "writing"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(60)
    proc.stdout.close()
    leftovers = [p for p in tmp_path.iterdir() if p.name != "big.pcd"]
    assert len(leftovers) == 1 and leftovers[0].name.startswith(f".big.pcd.graspkit-{proc.pid}-")
    assert leftovers[0].stat().st_size > 1_000_000  # the partial write was large
    assert target.read_bytes() == before  # the target is intact
    assert _fileio.stale_temp_files(target) == leftovers
    write_cloud(target, _box(30))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.pcd"]
    assert len(read_cloud(target)) == 30


def test_live_or_foreign_temporaries_are_kept(tmp_path):
    target = tmp_path / "c.ply"
    mine = tmp_path / f".c.ply.graspkit-{os.getpid()}-abc123.tmp"  # this process: a live write
    other = tmp_path / ".other.ply.graspkit-1-abc123.tmp"  # another target
    unrelated = tmp_path / ".c.ply.x.tmp"  # not a graspkit name
    parent = tmp_path / f".c.ply.graspkit-{os.getppid()}-abc123.tmp"  # a live process, recent
    old = tmp_path / f".c.ply.graspkit-{os.getppid()}-old000.tmp"  # a live pid, but an hour old
    for p in (mine, other, unrelated, parent, old):
        p.write_bytes(b"partial")
    stamp = time.time() - _fileio.STALE_TMP_SECONDS - 10
    os.utime(old, (stamp, stamp))
    write_cloud(target, _box(5))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["c.ply", mine.name, other.name, unrelated.name, parent.name])


def test_interrupt_removes_the_temporary(tmp_path, monkeypatch):
    def interrupted(fh, chunk):
        fh.write(chunk[:10])
        raise KeyboardInterrupt

    monkeypatch.setattr(_fileio, "_write_chunk", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_cloud(tmp_path / "c.npz", _box(5))
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# strict headers
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "header,match",
    [
        ("WIDTH 2\nHEIGHT 1\nPOINTS 1_0\n", r"POINTS value '1_0' is not an integer"),
        ("WIDTH +2\nHEIGHT 1\nPOINTS 2\n", r"WIDTH value '\+2' is not an integer"),
        ("WIDTH 2\nHEIGHT 1\nPOINTS +5\n", r"POINTS value '\+5' is not an integer"),
        ("WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 0 0 0 0\nPOINTS 2\n", r"VIEWPOINT quaternion .* norm 0"),
        ("HEIGHT 5\nPOINTS 2\n", r"HEIGHT 5 but no WIDTH"),
    ],
)
def test_strict_pcd_header(tmp_path, header, match):
    p = tmp_path / "h.pcd"
    p.write_text(HEADER + header + "DATA ascii\n0 0 0\n1 1 1\n")
    with pytest.raises(CloudFormatError, match="h.pcd: .*" + match):
        read_cloud(p)


def test_strict_ply_header(tmp_path):
    p = tmp_path / "h.ply"
    body = "property float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n"
    p.write_text("ply\nformat ascii 1.0\nelement vertex +2\n" + body)
    with pytest.raises(CloudFormatError, match=r"h.ply: element 'vertex' count value '\+2' is not an integer"):
        read_cloud(p)
    p.write_text("ply\nformat ascii 1.0\nobj_info graspkit_viewpoint 0 0 0 0 0 0 0\nelement vertex 2\n" + body)
    with pytest.raises(CloudFormatError, match="graspkit_viewpoint quaternion .* norm 0"):
        read_cloud(p)


def test_npz_zero_quaternion(tmp_path):
    p = tmp_path / "v.npz"
    np.savez(p, points=_box(3), viewpoint=np.zeros(7))
    with pytest.raises(CloudFormatError, match="v.npz: 'viewpoint' quaternion"):
        read_cloud(p)


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
def test_ply_extra_rows_warn_like_pcd(tmp_path, encoding):
    pts = _box(6)
    ply = write_cloud(tmp_path / "c.ply", pts, encoding, coords_dtype="float64")
    raw = ply.read_bytes().replace(b"element vertex 6", b"element vertex 4")
    ply.write_bytes(raw)
    with pytest.warns(ExtraDataWarning, match="c.ply: element vertex says 4 but the data has 6 rows; "
                      "the rows after the first 4 are ignored"):
        got = read_cloud(ply)
    np.testing.assert_array_equal(got.points, pts[:4])
    pcd = write_cloud(tmp_path / "c.pcd", pts, encoding, coords_dtype="float64")
    raw = pcd.read_bytes().replace(b"WIDTH 6", b"WIDTH 4").replace(b"POINTS 6", b"POINTS 4")
    pcd.write_bytes(raw)
    with pytest.warns(ExtraDataWarning, match="c.pcd: POINTS says 4 but the data has 6 rows; "
                      "the rows after the first 4 are ignored"):
        np.testing.assert_array_equal(read_cloud(pcd).points, pts[:4])


def test_exact_files_do_not_warn(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in ("a.ply", "a.pcd"):
            for enc in ("ascii", "binary"):
                read_cloud(write_cloud(tmp_path / name, _box(5), enc))
