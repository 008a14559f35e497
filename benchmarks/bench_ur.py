"""Benchmark: the free-wrist UR5's IK per grasp and ``filter_reachable(robot="ur5")`` on 100 grasps.

The same grasps as ``bench_robot.py`` (top-down, seeded random positions and rolls over the
ARC'17 tote, 5 cm above its floor), in the UR5's own work cell (``robot_workcell("ur5")``):

* ``ik``: :func:`graspkit.robot.ur.solve_ur_ik` of 50 reachable grasps; time per call = round / 50.
* ``filter``: :func:`graspkit.robot.filter_reachable` with ``robot="ur5"`` on 100 grasps
  (grasp + pre-grasp IK, self-collision), rolls as planned.

Run with ``pytest benchmarks/bench_ur.py``.  Goals (Baxter's): at most 2 ms per IK, 0.2 s for 100 grasps.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from graspkit.grasp import Grasps
from graspkit.robot import filter_reachable
from graspkit.robot.arms import robot_workcell
from graspkit.robot.ur import load_ur, solve_ur_ik

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_robot import tote_grasps as _baxter_tote_grasps  # noqa: E402

WC = robot_workcell("ur5")


def tote_grasps(n: int, seed: int) -> Grasps:
    """The grasps of ``bench_robot.py`` in the UR5's cell, for the wide gripper."""
    return _baxter_tote_grasps(n, seed, gripper="wide", workcell=WC)


def test_ur_ik_per_grasp(benchmark) -> None:
    arm = load_ur()
    kept, _ = filter_reachable(tote_grasps(60, 1), robot="ur5", cloud2base=WC.tote2base)
    targets = (WC.tote2base @ kept.poses)[:50]

    def run() -> int:
        return sum(solve_ur_ik(T, arm).success for T in targets)

    ok = benchmark(run)
    benchmark.extra_info["ik_calls"] = len(targets)
    assert ok == len(targets)


def test_ur_filter_reachable_100(benchmark) -> None:
    g = tote_grasps(100, 2)
    load_ur().nearest_seeds(np.eye(4))  # build the model and seed library first
    kept, rejected = benchmark(filter_reachable, g, robot="ur5", cloud2base=WC.tote2base)
    benchmark.extra_info["kept"] = len(kept)
    assert len(kept) + len(rejected) == 100
