"""Benchmark: voxel grid (5 mm) on the ARC'17 bin frame, beside Open3D's ``voxel_down_sample``.

The frame is the 640x480 depth image ``rgbd/arc2017_princeton_bin/input-0.depth.png``
back-projected with its intrinsics and camera pose: 307,200 rows (organized, NaN where the
sensor saw nothing), of which 192,143 are finite.  Open3D cannot take NaN rows, so both
libraries are timed on the finite points; graspkit is also timed on the whole organized frame.

Run with ``pytest benchmarks/bench_filters.py`` (the Open3D rows need the ``bench`` extra), or
interleaved -- graspkit and Open3D called in turn, per-run ratios -- with
``python benchmarks/bench_filters.py --rounds 40`` (``--before DIR``: also another checkout's
graspkit, for before/after in the same rounds).
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from graspkit.cloud.filters import voxel_grid

LEAF = 0.005
BIN = Path(__file__).resolve().parents[1] / "tests" / "data" / "rgbd" / "arc2017_princeton_bin"


def arc_frame() -> np.ndarray:
    """The organized ARC'17 frame in world coordinates, (307200, 3) with NaN rows."""
    K = np.loadtxt(BIN / "camera-0.intrinsics.txt")
    cam2world = np.loadtxt(BIN / "camera-0.pose.txt")
    try:
        from graspkit import cloud_from_depth
    except ImportError:  # before graspkit.cloud.io existed: back-project inline
        cloud_from_depth = None
    if cloud_from_depth is not None:
        return cloud_from_depth(BIN / "input-0.depth.png", K, depth_scale=1e-4, cam2world=cam2world).points
    from PIL import Image

    depth = np.asarray(Image.open(BIN / "input-0.depth.png"), dtype=np.float64) / 10000.0  # 0.1 mm units
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    z = np.where(depth > 0, depth, np.nan).ravel()
    cam = np.stack([(u.ravel() - K[0, 2]) * z / K[0, 0], (v.ravel() - K[1, 2]) * z / K[1, 1], z], axis=1)
    return cam @ cam2world[:3, :3].T + cam2world[:3, 3]


@pytest.fixture(scope="module")
def frame() -> np.ndarray:
    pts = arc_frame()
    assert pts.shape == (480 * 640, 3)
    return pts


@pytest.fixture(scope="module")
def finite(frame) -> np.ndarray:
    return np.ascontiguousarray(frame[np.isfinite(frame).all(axis=1)])


@pytest.mark.benchmark(group="voxel grid 5 mm, 192k finite points")
def test_voxel_grid_graspkit(benchmark, finite):
    res = benchmark(voxel_grid, finite, LEAF)
    assert res.counts.sum() == len(finite)
    benchmark.extra_info["points_in"] = len(finite)
    benchmark.extra_info["voxels_out"] = len(res.points)


@pytest.mark.benchmark(group="voxel grid 5 mm, 192k finite points")
def test_voxel_grid_open3d(benchmark, finite):
    o3d = pytest.importorskip("open3d")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(finite))
    out = benchmark(cloud.voxel_down_sample, LEAF)
    # Open3D anchors its grid at min - leaf / 2, graspkit (like PCL) at the origin: counts differ a little
    ours = len(voxel_grid(finite, LEAF).points)
    assert abs(len(out.points) - ours) < 0.05 * ours
    benchmark.extra_info["points_in"] = len(finite)
    benchmark.extra_info["voxels_out"] = len(out.points)


@pytest.mark.benchmark(group="voxel grid 5 mm, organized 307k-row frame")
def test_voxel_grid_graspkit_organized_frame(benchmark, frame):
    res = benchmark(voxel_grid, frame, LEAF)
    assert res.counts.sum() == np.isfinite(frame).all(axis=1).sum()
    benchmark.extra_info["points_in"] = len(frame)
    benchmark.extra_info["voxels_out"] = len(res.points)


@pytest.mark.benchmark(group="voxel grid 5 mm, organized 307k-row frame")
def test_voxel_grid_open3d_organized_frame(benchmark, frame):
    """The same task in Open3D: drop the NaN rows, then downsample (cloud built outside the timing)."""
    o3d = pytest.importorskip("open3d")

    def setup():
        return (o3d.geometry.PointCloud(o3d.utility.Vector3dVector(frame)),), {}

    def run(cloud):
        return cloud.remove_non_finite_points().voxel_down_sample(LEAF)

    out = benchmark.pedantic(run, setup=setup, rounds=30, warmup_rounds=2)
    benchmark.extra_info["points_in"] = len(frame)
    benchmark.extra_info["voxels_out"] = len(out.points)


def interleaved(rounds: int = 40, before: Path | None = None) -> dict:
    """Voxel grid of the 192k finite points: graspkit, Open3D (and ``before``) in turn.

    Returns the median and best wall times (ms) of each and the median per-round ratio to Open3D.
    """
    import open3d as o3d

    frame = arc_frame()
    pts = np.ascontiguousarray(frame[np.isfinite(frame).all(axis=1)])
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    with tempfile.TemporaryDirectory() as tmp:
        calls = {"graspkit": lambda: voxel_grid(pts, LEAF), "open3d": lambda: cloud.voxel_down_sample(LEAF)}
        if before is not None:
            shutil.copytree(before / "graspkit", Path(tmp) / "graspkit_before")
            sys.path.insert(0, tmp)
            old = importlib.import_module("graspkit_before.cloud.filters").voxel_grid
            calls["before"] = lambda: old(pts, LEAF)
        for fn in calls.values():
            fn()
        times = {key: [] for key in calls}
        for _ in range(rounds):
            for key, fn in calls.items():
                t0 = time.perf_counter()
                fn()
                times[key].append((time.perf_counter() - t0) * 1e3)
    out = {}
    for key, ts in times.items():
        ts = np.asarray(ts)
        out[f"{key}_median_ms"], out[f"{key}_best_ms"] = float(np.median(ts)), float(ts.min())
        if key != "open3d":
            out[f"{key}_ratio"] = float(np.median(ts / np.asarray(times["open3d"])))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="voxel grid, graspkit and Open3D interleaved")
    ap.add_argument("--rounds", type=int, default=40)
    ap.add_argument("--before", type=Path, default=None, help="another checkout to compare (its graspkit/)")
    args = ap.parse_args(argv)
    print(peer_line("voxel grid 5 mm, 192k points:", interleaved(args.rounds, args.before), digits=2))
    return 0


def peer_line(label: str, r: dict, digits: int = 1) -> str:
    """One line of an interleaved run: graspkit and Open3D medians and bests, the per-run ratio, and the
    other checkout's median and ratio when it was timed too."""
    w = digits + 5
    line = (f"{label} graspkit {r['graspkit_median_ms']:{w}.{digits}f} ms (best {r['graspkit_best_ms']:.{digits}f})"
            f"  Open3D {r['open3d_median_ms']:{w}.{digits}f} ms (best {r['open3d_best_ms']:.{digits}f})"
            f"  per-run ratio {r['graspkit_ratio']:.2f}")
    if "before_ratio" in r:
        line += f"  | before {r['before_median_ms']:{w}.{digits}f} ms, ratio {r['before_ratio']:.2f}"
    return line


if __name__ == "__main__":
    sys.exit(main())
