"""Benchmark: planning throughput with 1, 2 and 4 threads sharing one process.

Each round is a fixed batch of 24 mixed calls (CNA with both grippers, HAF, clutter, the centroid
baseline and Baxter's reach filter; AGILE is left out, its one call would dominate the batch) on
490 points of haf_grasping's ``pcd1.pcd``, spread over a ``ThreadPoolExecutor`` of 1, 2 or 4
workers.  ``extra_info["calls_per_s"]`` is the throughput of the median round.

The kernels are NumPy code: a thread holds the GIL between array operations and releases it inside
them, so threads overlap only where the large array operations run.  On a machine with ``c``
free cores the speed-up is bounded by ``c`` and by the share of time spent inside NumPy.

Run with ``pytest benchmarks/bench_concurrency.py``.
"""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import graspkit
from graspkit.cloud.io import read_cloud
from graspkit.grasp import Grasps

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
UP = (0.0, -1.0, 0.0)
BATCH = 24


def _calls() -> list[Callable[[], Any]]:
    from graspkit.robot import filter_reachable, load_workcell
    from graspkit.transforms import pose_from_rt, rot_x, rot_z

    pts = np.ascontiguousarray(read_cloud(DATA / "clouds" / "haf" / "pcd1.pcd").finite().points[::6])
    tote = load_workcell().tote2base[:3, 3] + [0.0, 0.0, 0.05]
    poses = np.array([pose_from_rt(rot_z(np.radians(y)) @ rot_x(np.pi), tote + [0.04 * i - 0.1, 0.0, 0.0])
                      for i, y in enumerate([30.0, 240.0, 60.0, 90.0])])
    kinds = [
        lambda: graspkit.plan_grasps(pts, "cna", "vacuum", rng=1, up=UP),
        lambda: graspkit.plan_grasps(pts, "cna", "pincher", rng=2, up=UP),
        lambda: graspkit.plan_grasps(pts, "haf", "pincher", rng=3, up=UP),
        lambda: graspkit.plan_grasps(pts, "clutter", "vacuum", rng=4, up=UP),
        lambda: graspkit.plan_grasps(pts, "centroid", "vacuum", up=UP),
        lambda: filter_reachable(Grasps(poses, gripper="pincher"), "left", rng=5),
    ]
    return [kinds[i % len(kinds)] for i in range(BATCH)]


@pytest.mark.parametrize("threads", [1, 2, 4])
def test_throughput(benchmark, threads: int) -> None:
    calls = _calls()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for c in calls[:6]:  # load the shipped models and the robot once
            c()
        with ThreadPoolExecutor(threads) as pool:

            def batch() -> list[Any]:
                return list(pool.map(lambda c: c(), calls))

            out = benchmark.pedantic(batch, rounds=5, iterations=1, warmup_rounds=1)
    assert len(out) == BATCH
    median = benchmark.stats.stats.median
    benchmark.extra_info["threads"] = threads
    benchmark.extra_info["calls_per_s"] = round(BATCH / median, 1)
