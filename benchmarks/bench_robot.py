"""Benchmark: Baxter IK per grasp and ``filter_reachable`` on 100 grasps.

Grasps are top-down grasps at seeded random positions and rolls over the ARC'17 tote of the
bundled work cell (tote frame = scene world; ``cloud2base = workcell.tote2base``):

* ``ik``: :func:`graspkit.robot.solve_ik` of 50 grasps the left arm reaches (thesis mount);
  the time per call is the round time / 50.
* ``filter``: :func:`graspkit.robot.filter_reachable` of 100 grasps (grasp + pre-grasp IK,
  self-collision), raw planner rolls (about half fall in the W1 dead zone) and after
  :func:`graspkit.robot.compensate_roll`; the stock mount for comparison.

Run with ``pytest benchmarks/bench_robot.py``.  Goals: at most 2 ms per IK, 0.2 s for 100 grasps.
"""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.grasp import Grasps
from graspkit.robot import compensate_roll, filter_reachable, load_arm, load_workcell, solve_ik
from graspkit.transforms import pose_from_rt, rot_x, rot_z

WC = load_workcell()


def tote_grasps(n: int, seed: int, gripper: str = "pincher", workcell=None) -> Grasps:
    """``n`` top-down grasps in the tote frame of ``workcell`` (default Baxter's), 5 cm above the floor, random roll."""
    rng = np.random.default_rng(seed)
    sx, sy, _ = (workcell or WC).tote_inner_size
    xy = (rng.random((n, 2)) - 0.5) * [sx - 0.1, sy - 0.1]
    yaw = rng.uniform(0, 2 * np.pi, n)
    poses = pose_from_rt(rot_z(yaw) @ rot_x(np.pi), np.c_[xy, np.full(n, 0.05)])
    return Grasps(poses, np.linspace(1, 0, n), gripper=gripper, method="bench")


@pytest.fixture(scope="module")
def reachable_targets() -> np.ndarray:
    g = compensate_roll(tote_grasps(200, 1), "left", cloud2base=WC.tote2base)
    kept, _ = filter_reachable(g, "left", cloud2base=WC.tote2base)
    return (WC.tote2base @ kept.poses)[:50]


def test_ik_per_grasp(benchmark, reachable_targets) -> None:
    arm = load_arm("left")

    def run() -> int:
        return sum(solve_ik(T, arm).success for T in reachable_targets)

    ok = benchmark(run)
    benchmark.extra_info["ik_calls"] = len(reachable_targets)
    benchmark.extra_info["solved"] = int(ok)
    assert ok == len(reachable_targets)


@pytest.mark.parametrize("case", ["thesis_raw", "thesis_compensated", "stock_raw"])
def test_filter_reachable_100(benchmark, case: str) -> None:
    g = tote_grasps(100, 2)
    mount = "stock" if case.startswith("stock") else "thesis"
    if case == "thesis_compensated":
        g = compensate_roll(g, "left", cloud2base=WC.tote2base)
    load_arm("left", mount).nearest_seeds(np.eye(4))  # build the model and seed library first
    kept, rejected = benchmark(filter_reachable, g, "left", cloud2base=WC.tote2base, mount=mount)
    benchmark.extra_info["kept"] = len(kept)
    benchmark.extra_info["rejected"] = {k: int(v) for k, v in rejected.info["rejected"].items()}
    assert len(kept) + len(rejected) == 100
