"""Benchmark: sample consensus, every estimator, beside Open3D ``segment_plane`` and pyransac3d.

Scenes (from ``sac_compare.py``): a 1 m plane of 30,000 points with 50 % uniform outliers (the
issue's speed target: PROSAC no slower than Open3D with an F1 at least as high), the tennis-ball
can of 5,000 points with 50 % outliers, and the real mOSD ``test0.pcd`` table (190k finite points).
Each benchmark also checks its result, so a fast wrong answer fails.

Run with ``pytest benchmarks/bench_sac.py`` (the peer rows need the ``bench`` extra).
``python benchmarks/sac_compare.py`` writes the full comparison table into ``docs/sac.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sac_compare import CAN_RADIUS, PLANE_NORMAL, angle_deg, can_scene, f1, plane_scene

from graspkit.cloud.sac import METHODS, fit

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
PLANE_GROUP = "plane, 30k points, 50% outliers"
CYL_GROUP = "cylinder (tennis-ball can), 5k points, 50% outliers"
REAL_GROUP = "plane, mOSD test0.pcd (190k finite points)"


@pytest.fixture(scope="module")
def plane():
    return plane_scene(n=30000, outliers=0.5, seed=0)


@pytest.fixture(scope="module")
def can():
    return can_scene(n=5000, outliers=0.5, seed=0)


@pytest.fixture(scope="module")
def test0():
    import graspkit

    cloud = graspkit.read_cloud(DATA / "clouds" / "pcl" / "test0.pcd")
    label = cloud.fields["label"].astype(int).ravel()
    return cloud, (label >= 1) & (label <= 9)


@pytest.mark.benchmark(group=PLANE_GROUP)
@pytest.mark.parametrize("method", METHODS)
def test_plane_graspkit(benchmark, plane, method):
    X, label = plane
    seeds = iter(range(10**6))
    params, mask, info = benchmark(lambda: fit(X, "plane", method=method, threshold=0.01, rng=next(seeds)))
    score = f1(mask, label)
    if method == "lmeds":
        # 50 % outliers is LMedS's breakdown point: some seeds lock onto an outlier-rich plane, so
        # only its time is compared here (its accuracy is tested up to 40 % in tests/cloud/test_sac.py).
        assert params is not None
    else:
        assert angle_deg(params.normal, PLANE_NORMAL) < 0.5 and score > 0.98
    benchmark.extra_info.update(f1=round(score, 4), iterations=info.iterations)


@pytest.mark.benchmark(group=PLANE_GROUP)
def test_plane_open3d(benchmark, plane):
    o3d = pytest.importorskip("open3d")
    X, label = plane
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(X))
    model, inliers = benchmark(cloud.segment_plane, 0.01, 3, 1000)
    mask = np.zeros(len(X), bool)
    mask[np.asarray(inliers)] = True
    score = f1(mask, label)
    assert angle_deg(np.asarray(model[:3]), PLANE_NORMAL) < 0.5 and score > 0.98
    benchmark.extra_info.update(f1=round(score, 4))


@pytest.mark.benchmark(group=CYL_GROUP)
@pytest.mark.parametrize("method", METHODS)
def test_cylinder_graspkit(benchmark, can, method):
    X, N, label = can
    seeds = iter(range(10**6))
    params, mask, info = benchmark(lambda: fit(X, "cylinder", method=method, normals=N, threshold=0.01, rng=next(seeds)))
    assert abs(params.radius - CAN_RADIUS) < 3e-3
    benchmark.extra_info.update(f1=round(f1(mask, label), 4), iterations=info.iterations, radius_mm=round(params.radius * 1e3, 2))


@pytest.mark.benchmark(group=CYL_GROUP)
def test_cylinder_pyransac3d(benchmark, can):
    pyrsc = pytest.importorskip("pyransac3d")
    X, _, label = can
    np.random.seed(0)  # pyransac3d samples from the global generator
    center, axis, radius, inliers = benchmark.pedantic(
        lambda: pyrsc.Cylinder().fit(X, thresh=0.01, maxIteration=1000), rounds=3, iterations=1
    )
    mask = np.zeros(len(X), bool)
    mask[np.asarray(inliers, dtype=np.intp)] = True
    assert radius > 0  # a result, however coarse: 3 points and no normals
    benchmark.extra_info.update(f1=round(f1(mask, label), 4), radius_mm=round(float(radius) * 1e3, 2))


@pytest.mark.benchmark(group=REAL_GROUP)
@pytest.mark.parametrize("method", ["prosac", "ransac", "msac"])
def test_real_table_graspkit(benchmark, test0, method):
    cloud, table = test0
    params, mask, info = benchmark(lambda: fit(cloud, "plane", method=method, threshold=0.01, rng=0))
    assert f1(mask, table) >= 0.95
    benchmark.extra_info.update(f1=round(f1(mask, table), 4), iterations=info.iterations)


@pytest.mark.benchmark(group=REAL_GROUP)
def test_real_table_open3d(benchmark, test0):
    o3d = pytest.importorskip("open3d")
    cloud, table = test0
    finite = cloud.finite_mask
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points[finite]))
    model, inliers = benchmark(pc.segment_plane, 0.01, 3, 1000)
    mask = np.zeros(len(cloud), bool)
    mask[np.flatnonzero(finite)[np.asarray(inliers)]] = True
    assert f1(mask, table) >= 0.95
    benchmark.extra_info.update(f1=round(f1(mask, table), 4))
