"""Benchmark: robust scoring (K = 16 perturbations of 200 candidates) and the swept-tool test.

* ``suction, book``: :func:`graspkit.robust.p_success` of 200 top-down vacuum candidates spread
  over the 25 x 18 cm top of a book, 30,000 points, 1 mm noise (the goal: at most 10 ms);
* ``pincher, bar``: 200 top-down Pincher candidates along a 2 cm wide, 25 cm long bar, 30,000 points;
* ``soft pinch``: :func:`graspkit.robust.soft_pinch` on a 30,000-point cloth with a fold;
* ``sweep, tote``: :func:`graspkit.collision.swept_collisions` of 200 tilted wide-gripper grasps
  against 20,000 points of a tote's floor and walls (the goal: a few ms), with the obstacles indexed
  once (``indexed``) and from the raw points;
* ``unseen``: building the :class:`graspkit.collision.UnseenSpace` of that tote, and the same
  sweep with it.

Run with ``pytest benchmarks/bench_robust.py``.  ``python benchmarks/bench_robust.py`` prints, per case,
the median wall time and the median CPU time of the process (``time.process_time``) over 9 runs: on a
shared machine the CPU time of these single-threaded kernels is the steadier figure.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from graspkit.collision import ObstacleIndex, UnseenSpace, swept_collisions
from graspkit.grippers import PINCHER, VACUUM, WIDE_PARALLEL
from graspkit.robust import p_success, soft_pinch
from graspkit.transforms import frame_from_approach, pose_from_rt

N_POINTS = 30_000
M = 200
DOWN = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])


def _book(rng):
    p = np.c_[rng.uniform(-0.125, 0.125, N_POINTS), rng.uniform(-0.09, 0.09, N_POINTS), np.full(N_POINTS, 0.03)]
    return p + rng.normal(0, 0.001, p.shape)


def _bar(rng):
    n = N_POINTS // 2
    top = np.c_[rng.uniform(-0.01, 0.01, n), rng.uniform(-0.125, 0.125, n), np.full(n, 0.05)]
    sides = np.c_[np.repeat([-0.01, 0.01], n // 2), rng.uniform(-0.125, 0.125, n), rng.uniform(0, 0.05, n)]
    p = np.concatenate([top, sides])
    return p + rng.normal(0, 0.001, p.shape)


def _tote(rng, n=20_000, size=(0.6, 0.4, 0.2)):
    sx, sy, sz = size
    area = np.array([sx * sy, 2 * sx * sz, 2 * sy * sz])
    k = rng.choice(3, n, p=area / area.sum())
    u = rng.uniform(-0.5, 0.5, (n, 3)) * size + [0, 0, sz / 2]
    s = rng.choice([-1.0, 1.0], n)
    u[k == 0, 2] = 0.0
    u[k == 1, 1] = s[k == 1] * sy / 2
    u[k == 2, 0] = s[k == 2] * sx / 2
    return u


@pytest.fixture(scope="module")
def scenes():
    rng = np.random.default_rng(0)
    book = _book(rng)
    bar = _bar(rng)
    xy = np.c_[rng.uniform(-0.1, 0.1, M), rng.uniform(-0.07, 0.07, M)]
    suction = pose_from_rt(np.repeat(DOWN[None], M, 0), np.c_[xy, np.full(M, 0.03)])
    pinch = pose_from_rt(np.repeat(DOWN[None], M, 0),
                         np.c_[rng.normal(0, 0.003, M), rng.uniform(-0.1, 0.1, M), np.full(M, 0.03)])
    app = rng.normal(size=(M, 3))
    app[:, 2] = -np.abs(app[:, 2]) - 1.0
    app /= np.linalg.norm(app, axis=1, keepdims=True)
    tilted = pose_from_rt(frame_from_approach(app), rng.uniform([-0.25, -0.15, 0.03], [0.25, 0.15, 0.12], (M, 3)))
    cloth_xy = rng.uniform(-0.1, 0.1, (N_POINTS, 2))
    cloth = np.c_[cloth_xy, 0.004 + 0.02 * np.exp(-((cloth_xy[:, 0] - 0.05) ** 2 + cloth_xy[:, 1] ** 2) / 0.03 ** 2)]
    return {"book": book, "bar": bar, "suction": suction, "pinch": pinch, "tote": _tote(rng), "tilted": tilted,
            "cloth": cloth}


def test_robust_suction_book(benchmark, scenes):
    benchmark.group = "robust"
    benchmark.name = "suction, book: K=16 x 200 candidates, 30k points"
    res = benchmark(p_success, scenes["suction"], scenes["book"], VACUUM, rng=0)
    assert res["p_success"].shape == (M,) and res["p_success"].mean() > 0.5


def test_robust_pincher_bar(benchmark, scenes):
    benchmark.group = "robust"
    benchmark.name = "pincher, bar: K=16 x 200 candidates, 30k points"
    res = benchmark(p_success, scenes["pinch"], scenes["bar"], PINCHER, rng=0)
    assert res["p_success"].shape == (M,) and res["p_success"].max() > 0.3


def test_soft_pinch_cloth(benchmark, scenes):
    benchmark.group = "robust"
    benchmark.name = "soft pinch, cloth, 30k points"
    res = benchmark(soft_pinch, scenes["cloth"], "pincher", floor_height=0.0, rng=0)
    assert res.thickness[0] > 0.015


def test_sweep_tote_indexed(benchmark, scenes):
    benchmark.group = "sweep"
    benchmark.name = "sweep, tote: 200 wide grasps, 20k points, indexed"
    index = ObstacleIndex(scenes["tote"])
    res = benchmark(swept_collisions, scenes["tilted"], WIDE_PARALLEL, index)
    assert 0 < res.hit.sum() < M


def test_sweep_tote_raw(benchmark, scenes):
    benchmark.group = "sweep"
    benchmark.name = "sweep, tote: 200 wide grasps, 20k points, index built in the call"
    res = benchmark(swept_collisions, scenes["tilted"], WIDE_PARALLEL, scenes["tote"])
    assert 0 < res.hit.sum() < M


def test_unseen_space_build(benchmark, scenes):
    benchmark.group = "sweep"
    benchmark.name = "unseen space of a 20k-point tote, built"
    space = benchmark(UnseenSpace, scenes["tote"], (0.0, 0.0, 1.0))
    assert space.coverage > 0.9


def test_sweep_tote_unseen(benchmark, scenes):
    benchmark.group = "sweep"
    benchmark.name = "sweep, tote: 200 wide grasps, 20k points, indexed, with the unseen space"
    index, space = ObstacleIndex(scenes["tote"]), UnseenSpace(scenes["tote"], (0.0, 0.0, 1.0))
    res = benchmark(swept_collisions, scenes["tilted"], WIDE_PARALLEL, index, unseen=space)
    assert res.hit.sum() >= swept_collisions(scenes["tilted"], WIDE_PARALLEL, index).hit.sum()


def _cases(s):
    index = ObstacleIndex(s["tote"])
    space = UnseenSpace(s["tote"], (0.0, 0.0, 1.0))
    return {
        "suction, book": lambda: p_success(s["suction"], s["book"], VACUUM, rng=0),
        "pincher, bar": lambda: p_success(s["pinch"], s["bar"], PINCHER, rng=0),
        "soft pinch, cloth": lambda: soft_pinch(s["cloth"], "pincher", floor_height=0.0, rng=0),
        "sweep, tote, indexed": lambda: swept_collisions(s["tilted"], WIDE_PARALLEL, index),
        "sweep, tote, raw": lambda: swept_collisions(s["tilted"], WIDE_PARALLEL, s["tote"]),
        "unseen space, built": lambda: UnseenSpace(s["tote"], (0.0, 0.0, 1.0)),
        "sweep, tote, unseen": lambda: swept_collisions(s["tilted"], WIDE_PARALLEL, index, unseen=space),
    }


if __name__ == "__main__":
    for name, run in _cases(scenes.__wrapped__()).items():
        run()
        wall, cpu = [], []
        for _ in range(9):
            t0, c0 = time.perf_counter(), time.process_time()
            run()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        print(f"{name:22s} wall {1e3 * np.median(wall):7.1f} ms   cpu {1e3 * np.median(cpu):7.1f} ms")
