"""Benchmark: clutter mode (graspkit.strategy.clutter) on rendered totes.

Planning time per pick is what the stow task charges to the robot's clock, so it is measured here
on the totes of the experiments: 5 and 20 items, SR300 640x480 with the default noise, seeded.

Run with ``pytest benchmarks/bench_clutter.py`` (add ``--benchmark-timer=time.process_time`` for
CPU time, which is steadier on a shared machine).
"""

from __future__ import annotations

import pytest

from graspkit.scene import make_scene, render
from graspkit.strategy.clutter import ClutterParams, extract_surfaces, remove_background, run_clutter
from graspkit.experiments.pick_step import draw_items


def _tote(n: int, seed: int):
    import numpy as np

    rng = np.random.default_rng(seed)
    scene = make_scene(draw_items(n, rng), rng=rng, clutter=True)
    return render(scene, rng=seed).cloud


@pytest.fixture(scope="module")
def tote5():
    return _tote(5, 0)


@pytest.fixture(scope="module")
def tote20():
    return _tote(20, 1)


def test_background_tote20(benchmark, tote20):
    keep = benchmark(remove_background, tote20)
    assert 0 < keep.sum() < len(keep)


def test_surfaces_tote20(benchmark, tote20):
    surfaces = benchmark(extract_surfaces, tote20, rng=0)
    assert len(surfaces) >= 5


@pytest.mark.parametrize("grippers", [("vacuum",), ("vacuum", "pincher")])
def test_clutter_cna_tote5(benchmark, tote5, grippers):
    res = benchmark(run_clutter, tote5, rng=0, params=ClutterParams(grippers=grippers))
    assert len(res.grasps) > 0


@pytest.mark.parametrize("grippers", [("vacuum",), ("vacuum", "pincher")])
def test_clutter_cna_tote20(benchmark, tote20, grippers):
    res = benchmark.pedantic(run_clutter, args=(tote20,), kwargs={"rng": 0, "params": ClutterParams(grippers=grippers)},
                             rounds=3, iterations=1)
    assert len(res.grasps) > 0


def test_clutter_cna_haf_tote20(benchmark, tote20):
    params = ClutterParams(planners=("cna", "haf"), grippers=("vacuum", "pincher"))
    res = benchmark.pedantic(run_clutter, args=(tote20,), kwargs={"rng": 0, "params": params}, rounds=3, iterations=1)
    assert len(res.grasps) > 0
