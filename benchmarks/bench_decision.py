"""Benchmark: one pick decision on a 5k-point segment, warm and in a fresh process.

A decision is ``Picker().plan(points)`` on the bundled ``pcd2`` sample (5,088 points, one object;
placed in the ARC'17 tote of the bundled work cell, ``cloud2base = workcell.tote2base``), then
:func:`graspkit.robot.filter_reachable` of its 20 best grasps on the arm of the chosen gripper
(Pincher left, vacuum right):

* ``warm``: both steps in a process that has made one decision already (goal: at most 25 ms);
* ``warm plan`` and ``warm filter``: the two steps alone;
* ``filter, mostly unreachable``: the top-down tote grid of the reach study (5 cm, every 15
  degrees of roll, 1,584 grasps, left arm, thesis mount, rolls as planned: 44 % reachable); goal at
  most 2 ms per grasp (``extra_info["ms_per_grasp"]``);
* ``fresh process``: a new interpreter runs ``import graspkit``, reads the cloud, plans and
  filters (imports and the Baxter model load included; goal at most 0.5 s).  The interpreter's
  own start-up (about 15-20 ms) is inside the wall time of the round.

Run with ``pytest benchmarks/bench_decision.py`` (``-s`` prints the fresh processes' own times).
Where the time of the fresh process goes:
``python -X importtime -c "$(python -c 'import benchmarks.bench_decision as b; print(b.DECISION)')"``
from the repository root.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TOP = 20


#: The decision a fresh process makes, timed from its first line (imports included).
DECISION = f"""
import sys, time
t0 = time.perf_counter()
import numpy as np
import graspkit
from graspkit.robot import filter_reachable, load_workcell
from graspkit.strategy.picker import ARM_FOR_GRIPPER, Picker

cloud = graspkit.read_cloud(graspkit.data.sample("pcd2"))
plan = Picker(rng=0).plan(cloud)
top = plan.grasps.take(np.arange(min({TOP}, len(plan.grasps))))
kept, _ = filter_reachable(top, ARM_FOR_GRIPPER.get(top.gripper, "left"), cloud2base=load_workcell().tote2base)
sys.stdout.write(f"{{len(kept)}} reachable of {{len(top)}}, {{1e3 * (time.perf_counter() - t0):.1f}} ms")
"""


@pytest.fixture(scope="module")
def setup():
    import graspkit
    from graspkit.robot import load_workcell
    from graspkit.strategy.picker import ARM_FOR_GRIPPER, Picker

    cloud = graspkit.read_cloud(graspkit.data.sample("pcd2"))
    picker = Picker(rng=0)
    c2b = load_workcell().tote2base
    plan = picker.plan(cloud)
    top = plan.grasps.take(np.arange(min(TOP, len(plan.grasps))))
    arm = ARM_FOR_GRIPPER.get(top.gripper, "left")
    exec(DECISION, {})  # models, seed libraries and caches loaded (the same code as a fresh process)
    return cloud, picker, c2b, top, arm


@pytest.mark.benchmark(group="pick decision, warm")
def test_decision_warm(benchmark, setup) -> None:
    from graspkit.robot import filter_reachable
    from graspkit.strategy.picker import ARM_FOR_GRIPPER

    cloud, picker, c2b, _, _ = setup

    def run():
        plan = picker.plan(cloud)
        top = plan.grasps.take(np.arange(min(TOP, len(plan.grasps))))
        return filter_reachable(top, ARM_FOR_GRIPPER.get(top.gripper, "left"), cloud2base=c2b)

    kept, rejected = benchmark(run)
    benchmark.extra_info.update(kept=len(kept), rejected=len(rejected))
    assert len(kept) + len(rejected) == TOP


@pytest.mark.benchmark(group="pick decision, warm")
def test_decision_warm_plan(benchmark, setup) -> None:
    cloud, picker, _, _, _ = setup
    plan = benchmark(picker.plan, cloud)
    benchmark.extra_info["strategy"] = plan.strategy.label
    assert plan.ok


@pytest.mark.benchmark(group="pick decision, warm")
def test_decision_warm_filter(benchmark, setup) -> None:
    from graspkit.robot import filter_reachable

    _, _, c2b, top, arm = setup
    kept, rejected = benchmark(filter_reachable, top, arm, cloud2base=c2b)
    benchmark.extra_info.update(kept=len(kept), rejected=len(rejected))
    assert len(kept) + len(rejected) == len(top)


@pytest.mark.benchmark(group="reachability, mostly unreachable")
def test_filter_mostly_unreachable(benchmark) -> None:
    from graspkit.grasp import Grasps
    from graspkit.robot import filter_reachable, load_workcell
    from graspkit.robot.study import _top_down_grid

    wc = load_workcell()
    pos = wc.tote_grid(spacing=0.05, height=0.05)
    poses = _top_down_grid(pos, np.radians(np.arange(0.0, 360.0, 15.0)))
    g = Grasps(poses, np.linspace(1.0, 0.0, len(poses)), gripper="pincher", method="grid")
    filter_reachable(g.take(np.arange(10)), "left")  # model and libraries loaded
    kept, rejected = benchmark.pedantic(filter_reachable, (g, "left"), rounds=3, iterations=1)
    benchmark.extra_info.update(grasps=len(g), kept=len(kept), reachable_fraction=len(kept) / len(g))
    if benchmark.stats is not None:
        benchmark.extra_info["ms_per_grasp"] = 1e3 * benchmark.stats.stats.min / len(g)
    assert 0.3 < len(kept) / len(g) < 0.6


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


@pytest.mark.benchmark(group="pick decision, fresh process")
def test_decision_fresh_process(benchmark) -> None:
    cmd = [sys.executable, "-c", DECISION]
    inner: list[str] = []

    def run() -> None:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), check=True)
        inner.append(proc.stdout.strip())

    benchmark.pedantic(run, rounds=7, iterations=1, warmup_rounds=1)
    print("\nfresh decision, inner times: " + "; ".join(inner))
    benchmark.extra_info["inner"] = inner
    assert all(s.endswith("ms") for s in inner)
