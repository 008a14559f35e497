"""Benchmark: the simulated grasp-and-lift (graspkit.evaluate).

Targets of issue 4: one trial attempt, from scene to outcome, in under 0.5 s excluding the planner on
2 cores; and labelling thousands of candidate poses for training.

* ``test_attempt_*``: one attempt of :func:`graspkit.evaluate.trials.run_attempt` with the
  ``centroid`` baseline planner (its own time, ~2 ms, is inside; the attempt record splits it out):
  fresh scene, SR300 render with noise, segment with leakage, outcome of the nominal and the
  perturbed pose (World build + one ray-engine call).
* ``test_outcome_*``: the outcome model alone on a prebuilt scene (World build + evaluation).
* ``test_label_*``: :func:`graspkit.training.data.label_grasps` on 5,000 poses of one scene (World prebuilt).

Run with ``pytest benchmarks/bench_evaluate.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.evaluate import ImprecisionParams, make_world, evaluate_poses
from graspkit.training.data import label_grasps, scene_world, topdown_poses
from graspkit.evaluate.trials import _planner_callable, run_attempt
from graspkit.grippers import get_gripper
from graspkit.scene import make_scene, render

ITEMS = ["composition_book", "expo_eraser", "toilet_brush", "windex"]


@pytest.fixture(scope="module", autouse=True)
def warm():
    """Load the item models and stable poses once (a one-off per process)."""
    for name in ITEMS:
        render(make_scene(name, rng=0), rng=0)


@pytest.mark.parametrize("item", ITEMS)
@pytest.mark.parametrize("gripper", ["vacuum", "pincher"])
def test_attempt(benchmark, item, gripper):
    _, plan = _planner_callable("centroid", {})
    spec = get_gripper(gripper)
    counter = iter(range(10**6))
    rec = benchmark(lambda: run_attempt(item, next(counter), seed=0, plan=plan, spec=spec,
                                        imprecision=ImprecisionParams()))
    benchmark.extra_info["sim_s"] = rec.sim_s
    benchmark.extra_info["planner_s"] = rec.planner_s
    assert rec.n_points > 0


@pytest.mark.parametrize("item", ITEMS)
def test_outcome_world_and_two_poses(benchmark, item):
    scene = make_scene(item, rng=1)
    top = scene.items[0].mesh.bounds[1, 2]
    poses = topdown_poses(np.repeat(scene.items[0].center_mass[None, :2], 2, axis=0), 0.0, top)
    out = benchmark(lambda: evaluate_poses(make_world(scene=scene, item_index=0), poses, "vacuum"))
    assert len(out) == 2


@pytest.mark.parametrize("gripper", ["pincher", "vacuum"])
def test_label_5000_poses(benchmark, gripper):
    scene = make_scene("toilet_brush", rng=0)
    world = scene_world(scene, 0)
    rng = np.random.default_rng(0)
    lo, hi = scene.items[0].mesh.bounds
    xy = rng.uniform(lo[:2], hi[:2], (5000, 2))
    poses = topdown_poses(xy, rng.uniform(0, np.pi, 5000), rng.uniform(0.0, hi[2], 5000))
    ok, reasons = benchmark(label_grasps, scene, 0, poses, gripper, world=world)
    benchmark.extra_info["success_rate"] = float(ok.mean())
    assert len(ok) == 5000
