"""Benchmark: ``graspkit evaluate`` of 40 items x 5 attempts on 1 process, 2 processes and a
2-worker Dask ``LocalCluster``, and the per-task overhead of each executor.

* ``test_evaluate_40x5[serial|workers2|dask2]``: :func:`graspkit.evaluate.isolated_trials` with CNA and
  the vacuum cup on every catalog item, 5 attempts each (200 tasks), one round.  ``workers2`` includes
  the start of its process pool; ``dask2`` runs on an already started cluster (its start is
  ``extra_info["cluster_start_s"]``), as on a cluster that is up before the run.  ``extra_info``
  holds the summed task time (``task_s``: scene, render, planner and outcome of every attempt), the
  speed-up to compute against ``serial``, and the load average at the start.
* ``test_task_overhead[mode-n]``: ``n`` = 2 and 202 no-op tasks on each executor (``serial`` and
  ``serial_journal``: the in-process loop without and with the JSONL journal).  The per-task
  overhead is the slope, ``(t(202) - t(2)) / 200``; ``t(2)`` is the fixed cost (a pool's start).
  ``dask2_chunk8`` sends 8 tasks per Dask task (``chunksize=8``).

* ``test_haf_training_data[serial|workers2|dask2]``: the training data of ``graspkit train haf`` for
  20 scenes (one task per scene: render, outcome labels for two grippers, negatives kept), one round;
  ``extra_info`` holds the summed task time and its ratio to the wall time.

Run with ``pytest benchmarks/bench_parallel.py --benchmark-columns=min,mean,rounds``.
"""

from __future__ import annotations

import os
import time

import pytest

from graspkit.evaluate import isolated_trials
from graspkit.evaluate.trials import resolve_items
from graspkit.parallel import run_tasks

ATTEMPTS = 5
NOOP_TASKS = 200


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
            Client(lc) as client:
        client.wait_for_workers(2)
        yield client, time.perf_counter() - t0


@pytest.mark.parametrize("mode", ["serial", "workers2", "dask2"])
def test_evaluate_40x5(benchmark, mode, cluster):
    items = resolve_items("all")
    kw = {"serial": {}, "workers2": {"workers": 2}, "dask2": {"scheduler": cluster[0]}}[mode]
    benchmark.extra_info["load_average_1min"] = os.getloadavg()[0]
    res = benchmark.pedantic(lambda: isolated_trials("cna", items, "vacuum", ATTEMPTS, rng=0, progress=False, **kw),
                             rounds=1, iterations=1)
    task_s = sum(r.sim_s + r.planner_s + r.robot_s for r in res.records)
    benchmark.extra_info.update(tasks=len(res.records), task_s=round(task_s, 2),
                                mean_task_s=round(task_s / len(res.records), 4), wall_s=round(res.wall_s, 2))
    if mode == "dask2":
        benchmark.extra_info["cluster_start_s"] = round(cluster[1], 2)
    assert len(res.records) == len(items) * ATTEMPTS


@pytest.mark.parametrize("n", [2, NOOP_TASKS + 2])
@pytest.mark.parametrize("mode", ["serial", "serial_journal", "workers2", "dask2", "dask2_chunk8"])
def test_task_overhead(benchmark, mode, n, cluster, tmp_path):
    tasks = list(range(1, n + 1))
    kw = {"serial": {}, "serial_journal": {"journal": tmp_path / "j.jsonl"}, "workers2": {"workers": 2},
          "dask2": {"scheduler": cluster[0]}, "dask2_chunk8": {"scheduler": cluster[0], "chunksize": 8}}[mode]
    # ``max(0, task)``: a no-op task whose function every worker can import (a builtin)
    out = benchmark.pedantic(lambda: run_tasks(max, tasks, shared=0, **kw), rounds=3, iterations=1)
    assert out == tasks


HAF_SCENES = 20


@pytest.mark.parametrize("mode", ["serial", "workers2", "dask2"])
def test_haf_training_data(benchmark, mode, cluster):
    """HAF training data of ``HAF_SCENES`` scenes (render, outcome labels of every tested window for
    the Pincher and the wide gripper, negatives kept): one task per scene, as ``graspkit train haf``."""
    from graspkit.training.haf_tasks import scene_tasks, scene_windows

    tasks, shared = scene_tasks(HAF_SCENES, ["pincher", "wide"], 0)
    kw = {"serial": {}, "workers2": {"workers": 2}, "dask2": {"scheduler": cluster[0]}}[mode]
    benchmark.extra_info["load_average_1min"] = os.getloadavg()[0]
    t0 = time.perf_counter()
    res = benchmark.pedantic(lambda: run_tasks(scene_windows, tasks, shared=shared, **kw), rounds=1, iterations=1)
    wall = time.perf_counter() - t0
    task_s = sum(r["task_s"] for r in res if r is not None)
    benchmark.extra_info.update(tasks=len(tasks), task_s=round(task_s, 2), wall_s=round(wall, 2),
                                task_over_wall=round(task_s / wall, 3))
    if mode == "dask2":
        benchmark.extra_info["cluster_start_s"] = round(cluster[1], 2)
    assert sum(r is not None for r in res) >= HAF_SCENES - 2
