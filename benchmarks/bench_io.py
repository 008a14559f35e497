"""Benchmark: PCD read, graspkit beside Open3D's ``read_point_cloud`` in the same run.

Files:

* ``haf/table1_mult_obj_rcs_1428580506606673.pcd``: 102,876 points, x y z, binary_compressed.
* ``pcl/test0.pcd``: 307,200 points (organized 640x480), label x y z rgba, binary_compressed.
* ``test0.pcd`` re-written by graspkit as ``binary`` and ``ascii`` (same points and fields).

Run with ``pytest benchmarks/bench_io.py`` (the Open3D rows need the ``bench`` extra).
Target: 300k points of binary_compressed in under 50 ms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from graspkit.cloud.io import read_cloud, write_cloud

CLOUDS = Path(__file__).resolve().parents[1] / "tests" / "data" / "clouds"
TABLE = CLOUDS / "haf" / "table1_mult_obj_rcs_1428580506606673.pcd"
TEST0 = CLOUDS / "pcl" / "test0.pcd"


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("bench_io")
    cloud = read_cloud(TEST0)
    paths = {"table1 binary_compressed 103k": TABLE, "test0 binary_compressed 307k": TEST0}
    for enc in ("binary", "ascii"):
        p = out / f"test0_{enc}.pcd"
        write_cloud(p, cloud, enc)
        paths[f"test0 {enc} 307k"] = p
    return paths


CASES = ["table1 binary_compressed 103k", "test0 binary_compressed 307k", "test0 binary 307k", "test0 ascii 307k"]


@pytest.mark.parametrize("case", CASES)
def test_read_graspkit(benchmark, files, case):
    benchmark.group = f"PCD read: {case}"
    cloud = benchmark(read_cloud, files[case])
    assert len(cloud) in (102876, 307200)
    benchmark.extra_info["points"] = len(cloud)


@pytest.mark.parametrize("case", CASES)
def test_read_open3d(benchmark, files, case):
    o3d = pytest.importorskip("open3d")
    benchmark.group = f"PCD read: {case}"
    pcd = benchmark(o3d.io.read_point_cloud, str(files[case]))
    ours = read_cloud(files[case])
    assert len(pcd.points) == len(ours)
    theirs = np.asarray(pcd.points)
    fin = ours.finite_mask
    np.testing.assert_allclose(theirs[fin], ours.points[fin], atol=1e-6)  # same numbers
