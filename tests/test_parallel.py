"""The execution layer: the same results on 1 process, 2 processes and a 2-worker Dask cluster,
nothing lost when a worker is killed, the JSONL journal and resume."""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

from graspkit.cli import main
from graspkit.errors import InvalidParameterError, MissingDependencyError
from graspkit.evaluate import isolated_trials
from graspkit.parallel import Journal, read_journal, run_tasks, task_seeds
from graspkit.planners import plan_grasps

ITEMS = ["composition_book", "expo_eraser"]
ATTEMPTS = 2
TIMING_KEYS = {"wall_s", "sim_s", "planner_s", "robot_s", "timing"}


def _untimed(obj):
    """A result without its measured times (they differ between any two runs, even serial ones)."""
    if isinstance(obj, dict):
        return {k: _untimed(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [_untimed(v) for v in obj]
    return obj


def _json(res) -> str:
    return json.dumps(_untimed(res.to_dict()), sort_keys=True)


def _killing_planner(cloud, *, gripper, up, rng, marker, **params):
    """The centroid planner, but the first call (in any process) kills its own process."""
    m = Path(marker)
    if not m.exists():
        m.write_text("killed once")
        os.kill(os.getpid(), signal.SIGKILL)
    return plan_grasps(cloud, method="centroid", gripper=gripper, up=up, rng=rng, **params)


_CALLS: list[int] = []


def _watching_planner(cloud, *, gripper, up, rng, journal, **params):
    """The centroid planner; records how many lines ``journal`` has at each call (serial runs only)."""
    _CALLS.append(len(Path(journal).read_text().splitlines()))
    return plan_grasps(cloud, method="centroid", gripper=gripper, up=up, rng=rng, **params)


def _draw(scale, seed):
    return float(np.random.default_rng(seed).normal(scale=scale))


@pytest.fixture(scope="module")
def dask_client():
    import cloudpickle
    from dask.distributed import Client, LocalCluster

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, memory_limit="1.5GiB",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def serial_run():
    return isolated_trials("cna", ITEMS, "vacuum", ATTEMPTS, rng=3, progress=False)


def test_same_results_for_1_and_2_processes_and_a_dask_cluster(serial_run, dask_client):
    two = isolated_trials("cna", ITEMS, "vacuum", ATTEMPTS, rng=3, progress=False, workers=2)
    cluster = isolated_trials("cna", ITEMS, "vacuum", ATTEMPTS, rng=3, progress=False, scheduler=dask_client)
    seeds = task_seeds(9, 7)
    chunked = run_tasks(_draw, seeds, shared=1.0, scheduler=dask_client, chunksize=3)
    assert chunked == run_tasks(_draw, seeds, shared=1.0)  # 3 + 3 + 1 tasks per Dask task, in order
    ref = _json(serial_run)
    assert len(serial_run.records) == len(ITEMS) * ATTEMPTS
    assert [(r.item, r.attempt) for r in two.records] == [(r.item, r.attempt) for r in serial_run.records]
    assert _json(two) == ref
    assert _json(cluster) == ref
    other_seed = isolated_trials("cna", ITEMS, "vacuum", ATTEMPTS, rng=4, progress=False)
    assert _json(other_seed) != ref  # the comparison can fail


def test_killed_local_worker_loses_nothing(tmp_path):
    marker = tmp_path / "marker"
    marker.write_text("")  # the reference run kills nobody
    kw = dict(rng=5, progress=False, planner_params={"marker": str(marker)})
    ref = isolated_trials(_killing_planner, ITEMS, "vacuum", ATTEMPTS, **kw)
    marker.unlink()
    journal = tmp_path / "trials.jsonl"
    got = isolated_trials(_killing_planner, ITEMS, "vacuum", ATTEMPTS, workers=2, journal=journal, **kw)
    assert marker.exists()  # a worker was killed
    assert _json(got) == _json(ref)
    _, done = read_journal(journal)
    assert sorted(done) == sorted(f"{i}/{k}" for i in ITEMS for k in range(ATTEMPTS))


def test_killed_dask_worker_loses_nothing(tmp_path, dask_client):
    marker = tmp_path / "marker"
    marker.write_text("")
    kw = dict(rng=6, progress=False, planner_params={"marker": str(marker)})
    ref = isolated_trials(_killing_planner, ITEMS, "vacuum", ATTEMPTS, **kw)
    marker.unlink()
    got = isolated_trials(_killing_planner, ITEMS, "vacuum", ATTEMPTS, scheduler=dask_client, **kw)
    assert marker.exists()
    assert _json(got) == _json(ref)


def test_journal_streams_one_line_per_finished_task(tmp_path):
    journal = tmp_path / "t.jsonl"
    _CALLS.clear()
    res = isolated_trials(_watching_planner, ITEMS, "vacuum", ATTEMPTS, rng=1, progress=False, journal=journal,
                          planner_params={"journal": str(journal)})
    n = len(ITEMS) * ATTEMPTS
    assert _CALLS == [1 + i for i in range(n)]  # header + the attempts finished before this one
    lines = [json.loads(s) for s in journal.read_text().splitlines()]
    assert lines[0]["graspkit_journal"] == 1 and len(lines) == 1 + n
    assert [ln["key"] for ln in lines[1:]] == [f"{r.item}/{r.attempt}" for r in res.records]
    assert [ln["result"]["success"] for ln in lines[1:]] == [r.success for r in res.records]


def test_resume_runs_only_the_missing_attempts(tmp_path):
    journal = tmp_path / "t.jsonl"
    kw = dict(rng=2, progress=False, journal=journal, planner_params={"journal": str(journal)})
    full = isolated_trials(_watching_planner, ITEMS, "vacuum", ATTEMPTS, **kw)
    lines = journal.read_text().splitlines(keepends=True)
    journal.write_text("".join(lines[:3]) + lines[3][:25])  # two attempts done, a third cut off by a kill
    _CALLS.clear()
    resumed = isolated_trials(_watching_planner, ITEMS, "vacuum", ATTEMPTS, resume=True, **kw)
    assert len(_CALLS) == len(ITEMS) * ATTEMPTS - 2
    assert _json(resumed) == _json(full)
    assert len(read_journal(journal)[1]) == len(ITEMS) * ATTEMPTS
    _CALLS.clear()
    again = isolated_trials(_watching_planner, ITEMS, "vacuum", ATTEMPTS, resume=True, **kw)
    assert _CALLS == [] and _json(again) == _json(full)
    with pytest.raises(InvalidParameterError, match="another run"):  # another seed: never mixed
        isolated_trials(_watching_planner, ITEMS, "vacuum", ATTEMPTS, resume=True,
                        **{**kw, "rng": 3})


def test_evaluate_command_workers_and_resume(tmp_path, serial_run):
    out = tmp_path / "ev"
    args = ["evaluate", "--planner", "cna", "--gripper", "vacuum", "--items", ",".join(ITEMS), "--attempts",
            str(ATTEMPTS), "--seed", "3", "--out", str(out), "--no-figures", "--no-progress"]
    assert main([*args, "--workers", "2"]) == 0
    doc = json.loads((out / "results.json").read_text())["strategies"][0]
    assert json.dumps(_untimed(doc), sort_keys=True) == _json(serial_run)
    journal = out / "trials_cna_vacuum.jsonl"
    assert len(read_journal(journal)[1]) == len(ITEMS) * ATTEMPTS
    assert main([*args, "--resume"]) == 0  # everything done: nothing reruns, the same report
    doc2 = json.loads((out / "results.json").read_text())["strategies"][0]
    assert _untimed(doc2) == _untimed(doc)


def test_run_tasks_seeds_order_and_errors(tmp_path):
    seeds = task_seeds(0, 6)
    assert [s.spawn_key for s in seeds] == [(i,) for i in range(6)]
    assert task_seeds(0, 3)[2].generate_state(2).tolist() == seeds[2].generate_state(2).tolist()
    a = run_tasks(_draw, seeds, shared=2.0)
    assert a == [_draw(2.0, s) for s in seeds] and len(set(a)) == 6
    with pytest.raises(InvalidParameterError, match="workers"):
        run_tasks(_draw, seeds, shared=1.0, workers=0)
    with pytest.raises(InvalidParameterError, match="unique"):
        run_tasks(_draw, seeds[:2], shared=1.0, keys=["a", "a"])
    with pytest.raises(InvalidParameterError, match="picklable"):
        run_tasks(lambda s, t: t, [1, 2], workers=2)
    with pytest.raises(InvalidParameterError, match="not a graspkit task journal"):
        (tmp_path / "x.jsonl").write_text('{"key": 1}\n')
        Journal(tmp_path / "x.jsonl", resume=True)


def test_scheduler_without_dask_raises_missing_dependency(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)
    with pytest.raises(MissingDependencyError, match="graspkit\\[distributed\\]"):
        run_tasks(_draw, task_seeds(0, 2), shared=1.0, scheduler="tcp://127.0.0.1:8786")


def test_experiments_oracle_same_on_two_processes():
    from dataclasses import replace

    from graspkit.experiments.runner import quick_params, run_experiments

    p = replace(quick_params(seed=0, items=["composition_book"]), stages=("oracle",), oracle_placements=1)
    serial = run_experiments(p, progress=False)
    two = run_experiments(p, progress=False, workers=2)  # the vacuum and the Pincher task on one worker each
    assert list(serial.oracle) == ["composition_book"] and list(serial.oracle["composition_book"]) == [
        "pincher", "vacuum"]
    assert json.dumps(two.oracle, sort_keys=True) == json.dumps(serial.oracle, sort_keys=True)
    assert serial.oracle["composition_book"]["vacuum"]["liftable"]  # the oracle found something to compare
