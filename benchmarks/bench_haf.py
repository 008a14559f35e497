"""Benchmark: HAF end to end on the real haf_grasping clouds (56 x 56 grid, 13 rolls).

Each round is one ``graspkit.plan_grasps(cloud, method="haf", gripper=...)`` call: height grids of
all 13 rolls, integral images, the windows to test, ~300 HAF features per window, the SVM (the
shipped model, evaluated in NumPy), smoothing, best cells and grasps.  The model and feature set
are loaded once before timing (a one-off per process).  The thesis measured up to 11 s for HAF
(its C++ node shells out to libsvm once per roll); the target here is a median of at most 100 ms.

Besides the wall-clock rounds, ``extra_info["cpu_ms_1thread"]`` records the smallest CPU time
(``time.process_time``) of 5 calls with OpenBLAS limited to one thread: on a shared machine it is
close to what one idle core would take, whatever the other jobs do.

Run with ``pytest benchmarks/bench_haf.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

import graspkit
from graspkit.haf import run_haf

HAF = Path(__file__).resolve().parents[1] / "tests" / "data" / "clouds" / "haf"
CLOUDS = ["pcd1.pcd", "pcd2.pcd", "pcd3.pcd", "table1_mult_obj_rcs_1428580506606673.pcd"]


@pytest.fixture(scope="module")
def clouds() -> dict[str, graspkit.Cloud]:
    out = {name: graspkit.read_cloud(HAF / name) for name in CLOUDS}
    for c in out.values():  # warm-up: model and feature files, compiled corner matrices
        for gripper in ("pincher", "wide"):
            graspkit.plan_grasps(c, method="haf", gripper=gripper)
    return out


@pytest.mark.parametrize("gripper", ["pincher", "wide"])
@pytest.mark.parametrize("name", CLOUDS)
def test_haf_end_to_end(benchmark, clouds, name: str, gripper: str) -> None:
    cloud = clouds[name]
    grasps = benchmark(lambda: graspkit.plan_grasps(cloud, method="haf", gripper=gripper))
    res = run_haf(cloud, gripper=gripper)
    benchmark.extra_info["points"] = int(len(cloud))
    benchmark.extra_info["windows_tested"] = int(res.tested.sum())
    benchmark.extra_info["grasps"] = int(len(grasps))
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        cpu = []
        for _ in range(5):
            t0 = time.process_time()
            graspkit.plan_grasps(cloud, method="haf", gripper=gripper)
            cpu.append(time.process_time() - t0)
    benchmark.extra_info["cpu_ms_1thread"] = round(1e3 * min(cpu), 1)
    assert res.grids.heights.shape == (13, 56, 56)
    assert np.isfinite(grasps.scores).all()
