"""Benchmark: what a new user waits for, each in a fresh Python process.

* ``import graspkit``;
* the first ``plan_grasps(cloud, "cna")`` on the bundled ``pcd2`` sample, imports included
  (``import graspkit``, ``read_cloud``, the planner's own imports, the call);
* a second call in the same process (the warm cost, for comparison);
* ``graspkit --help``.

Each round starts a new interpreter, so the interpreter's own start-up (about 15-20 ms) is inside
the wall time of the round.  The snippets also time themselves from their first line; those inner
times are printed with ``-s``.

Run with ``pytest benchmarks/bench_first_use.py`` (``-s`` to see the inner times), or see where
the import time goes with
``python -X importtime -c "import graspkit; graspkit.plan_grasps(graspkit.read_cloud(graspkit.data.sample('pcd2')), 'cna')"``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SNIPPETS = {
    "import graspkit": "import graspkit",
    "first plan_grasps cna (imports included)": (
        "import graspkit\n"
        "cloud = graspkit.read_cloud(graspkit.data.sample('pcd2'))\n"
        "graspkit.plan_grasps(cloud, 'cna', rng=0)\n"
    ),
    "first + second plan_grasps cna": (
        "import graspkit\n"
        "cloud = graspkit.read_cloud(graspkit.data.sample('pcd2'))\n"
        "graspkit.plan_grasps(cloud, 'cna', rng=0)\n"
        "t1 = time.perf_counter()\n"
        "graspkit.plan_grasps(cloud, 'cna', rng=0)\n"
        "print(f'second call {1e3 * (time.perf_counter() - t1):.1f} ms', file=sys.stderr)\n"
    ),
}


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _run_snippet(code: str) -> str:
    wrapped = ("import sys, time\nt0 = time.perf_counter()\n" + code +
               "\nprint(f'inner {1e3 * (time.perf_counter() - t0):.1f} ms', file=sys.stderr)\n")
    proc = subprocess.run([sys.executable, "-c", wrapped], capture_output=True, text=True, env=_env(), check=True)
    return proc.stderr


@pytest.mark.parametrize("name", list(SNIPPETS))
def test_fresh_process(benchmark, name: str) -> None:
    lines: list[str] = []
    benchmark.pedantic(lambda: lines.append(_run_snippet(SNIPPETS[name])), rounds=7, iterations=1, warmup_rounds=1)
    inner = [ln for out in lines for ln in out.splitlines() if ln.endswith(" ms")]
    print(f"\n{name}: " + "; ".join(inner))
    assert inner


def test_cli_help(benchmark) -> None:
    cmd = [sys.executable, "-c", "import sys; from graspkit.cli import main; sys.argv = ['graspkit', '--help']; main()"]

    def run() -> int:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=_env())
        return proc.returncode

    codes = benchmark.pedantic(lambda: run(), rounds=7, iterations=1, warmup_rounds=1)
    assert codes == 0
