"""Benchmark: normals on 30k real points, beside Open3D's ``estimate_normals``.

The points are a seeded random 30,000 of the 192,143 finite points of the ARC'17 bin frame (see
``bench_filters.py``).  Three neighbourhoods: k = 20 nearest (the headline row, Open3D
``KDTreeSearchParamKNN(20)``), all neighbours within 1 cm (about 22 on average here,
``KDTreeSearchParamRadius(0.01)``), and at most 30 within 1 cm (``KDTreeSearchParamHybrid``).
graspkit's timing includes building its KD-tree, orienting to the viewpoint and the curvature;
Open3D's includes building its KD-tree (it returns no curvature).

Run with ``pytest benchmarks/bench_normals.py`` (the Open3D rows need the ``bench`` extra), or
interleaved -- graspkit and Open3D called in turn, ``R`` rounds, per-run ratios -- with
``python benchmarks/bench_normals.py --rounds 30``; ``--before DIR`` adds the graspkit of another
checkout (``DIR/graspkit``, imported under another name) to the same rounds, for before/after.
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

from graspkit.cloud.normals import estimate_normals

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_filters import arc_frame, peer_line  # noqa: E402

N_POINTS = 30_000
RADIUS = 0.01
MAX_NN = 30


@pytest.fixture(scope="module")
def points() -> np.ndarray:
    return _points()


def _open3d_cloud(points):
    o3d = pytest.importorskip("open3d")
    return o3d, o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))


def _agreement_deg(ours: np.ndarray, theirs: np.ndarray) -> float:
    ok = np.isfinite(ours).all(axis=1)
    cos = np.abs(np.sum(ours[ok] * theirs[ok], axis=1)).clip(0, 1)
    return float(np.degrees(np.median(np.arccos(cos))))


@pytest.mark.benchmark(group="normals, 30k points, k = 20")
def test_normals_knn_graspkit(benchmark, points):
    normals, _ = benchmark(estimate_normals, points, k=20)
    assert np.isfinite(normals).all()


@pytest.mark.benchmark(group="normals, 30k points, k = 20")
def test_normals_knn_open3d(benchmark, points):
    o3d, cloud = _open3d_cloud(points)
    benchmark(cloud.estimate_normals, o3d.geometry.KDTreeSearchParamKNN(20))
    ours, _ = estimate_normals(points, k=20)
    assert _agreement_deg(ours, np.asarray(cloud.normals)) < 0.01  # same neighbourhoods, same PCA


@pytest.mark.benchmark(group="normals, 30k points, radius 1 cm")
def test_normals_radius_graspkit(benchmark, points):
    normals, _ = benchmark(estimate_normals, points, radius=RADIUS)
    assert np.isfinite(normals).mean() > 0.95


@pytest.mark.benchmark(group="normals, 30k points, radius 1 cm")
def test_normals_radius_open3d(benchmark, points):
    o3d, cloud = _open3d_cloud(points)
    benchmark(cloud.estimate_normals, o3d.geometry.KDTreeSearchParamRadius(RADIUS))
    ours, _ = estimate_normals(points, radius=RADIUS)
    assert _agreement_deg(ours, np.asarray(cloud.normals)) < 0.01


@pytest.mark.benchmark(group="normals, 30k points, at most 30 within 1 cm")
def test_normals_hybrid_graspkit(benchmark, points):
    normals, _ = benchmark(estimate_normals, points, radius=RADIUS, max_nn=MAX_NN)
    assert np.isfinite(normals).mean() > 0.95


@pytest.mark.benchmark(group="normals, 30k points, at most 30 within 1 cm")
def test_normals_hybrid_open3d(benchmark, points):
    o3d, cloud = _open3d_cloud(points)
    benchmark(cloud.estimate_normals, o3d.geometry.KDTreeSearchParamHybrid(RADIUS, MAX_NN))
    ours, _ = estimate_normals(points, radius=RADIUS, max_nn=MAX_NN)
    assert _agreement_deg(ours, np.asarray(cloud.normals)) < 0.01


def _load_before(checkout: Path, tmp: Path):
    """``estimate_normals`` of another checkout's graspkit, imported as ``graspkit_before``."""
    shutil.copytree(checkout / "graspkit", tmp / "graspkit_before")
    sys.path.insert(0, str(tmp))
    return importlib.import_module("graspkit_before.cloud.normals").estimate_normals


def interleaved(rounds: int = 30, before: Path | None = None) -> list[dict]:
    """Each neighbourhood: graspkit, Open3D (and ``before``) called in turn ``rounds`` times.

    Returns one dict per neighbourhood: median and best wall times (ms) of each contender, and
    the median of the per-round ratios to Open3D.
    """
    import open3d as o3d

    pts = _points()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    P = o3d.geometry
    modes = [("k = 20", {"k": 20}, P.KDTreeSearchParamKNN(20)),
             ("radius 1 cm", {"radius": RADIUS}, P.KDTreeSearchParamRadius(RADIUS)),
             ("at most 30 within 1 cm", {"radius": RADIUS, "max_nn": MAX_NN}, P.KDTreeSearchParamHybrid(RADIUS, MAX_NN))]
    with tempfile.TemporaryDirectory() as tmp:
        old = _load_before(before, Path(tmp)) if before is not None else None
        rows = []
        for name, kw, prm in modes:
            calls = {"graspkit": lambda kw=kw: estimate_normals(pts, **kw),
                     "open3d": lambda prm=prm: cloud.estimate_normals(prm)}
            if old is not None:
                calls["before"] = lambda kw=kw: old(pts, **kw)
            times = {key: [] for key in calls}
            for fn in calls.values():
                fn()  # warm up
            for _ in range(rounds):
                for key, fn in calls.items():
                    t0 = time.perf_counter()
                    fn()
                    times[key].append((time.perf_counter() - t0) * 1e3)
            row = {"mode": name}
            for key, ts in times.items():
                ts = np.asarray(ts)
                row[f"{key}_median_ms"] = float(np.median(ts))
                row[f"{key}_best_ms"] = float(ts.min())
                if key != "open3d":
                    row[f"{key}_ratio"] = float(np.median(ts / np.asarray(times["open3d"])))
            rows.append(row)
    return rows


def _points() -> np.ndarray:
    frame = arc_frame()
    finite = frame[np.isfinite(frame).all(axis=1)]
    pick = np.sort(np.random.default_rng(0).choice(len(finite), N_POINTS, replace=False))
    return np.ascontiguousarray(finite[pick])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="normals, graspkit and Open3D interleaved")
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--before", type=Path, default=None, help="another checkout to compare (its graspkit/)")
    args = ap.parse_args(argv)
    for row in interleaved(args.rounds, args.before):
        print(peer_line(f"{row['mode']:24s}", row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
