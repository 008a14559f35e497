"""Benchmark: CNA end to end, on a 30k-point single item and on the real clouds.

Every row is one call of :func:`graspkit.cna.plan_cna` from the raw points to the ranked
``Grasps`` (voxel grid, floor removal, PROSAC plane / cylinder, centroid, cup-patch fits, poses,
scoring).  The thesis measured up to 2 s for its ``getGraspsWRot()`` (Figure 4.2); the goal here is
a median of at most 20 ms.

* ``book``: a 25 x 18 x 3 cm box seen with its top and four sides, 30,000 points, 1 mm noise (the
  plane path; "auto" stops at the plane);
* ``lying can``: the visible half of a tennis-ball can lying down, 30,000 points ("auto" fits
  the plane and the cylinder, with normals, and compares them);
* ``book, Pincher`` and ``book, stow``: the same book with the other gripper and mode;
* ``book, 1 BLAS thread``: the same call inside ``threadpoolctl.threadpool_limits(1)``, to show
  what OpenBLAS's thread start-up costs on small matrices on a shared machine;
* the real clouds: haf_grasping's ``pcd2.pcd`` (5,088 points, robot frame) and the two box segments
  of the PCL/OSD ``test0.pcd`` (Kinect, camera frame, ``up`` from the table plane).

Run with ``pytest benchmarks/bench_cna.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit
from graspkit.cloud import sac
from graspkit.cna import plan_cna

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
N_POINTS = 30_000


def _box(center, size, n, rng, noise=0.001):
    gen = np.random.default_rng(rng)
    sx, sy, sz = size
    faces = {"top": sx * sy, "+x": sy * sz, "-x": sy * sz, "+y": sx * sz, "-y": sx * sz}
    total = sum(faces.values())
    parts = []
    for face, area in faces.items():
        u = gen.uniform(-0.5, 0.5, (int(round(n * area / total)), 3)) * [sx, sy, sz]
        if face == "top":
            u[:, 2] = sz / 2
        else:
            axis = 0 if "x" in face else 1
            u[:, axis] = size[axis] / 2 * (1 if face[0] == "+" else -1)
        parts.append(u)
    p = np.vstack(parts)[:n] + np.asarray(center)
    return p + gen.normal(0, noise, p.shape)


def _lying_can(n, rng, r=0.0385, length=0.25, noise=0.001):
    gen = np.random.default_rng(rng)
    t = gen.uniform(-length / 2, length / 2, n)
    th = gen.uniform(-np.pi / 2, np.pi / 2, n)
    p = np.column_stack([t, r * np.sin(th), r + r * np.cos(th)])
    return p + gen.normal(0, noise, p.shape)


@pytest.fixture(scope="module")
def book() -> np.ndarray:
    return _box((0.10, 0.05, 0.015), (0.25, 0.18, 0.03), N_POINTS, 1)


@pytest.fixture(scope="module")
def can() -> np.ndarray:
    return _lying_can(N_POINTS, 2)


@pytest.fixture(scope="module")
def osd_boxes():
    cloud = graspkit.read_cloud(DATA / "clouds" / "pcl" / "test0.pcd")
    label = cloud.fields["label"].astype(int).reshape(-1)
    finite = cloud.finite_mask
    table = cloud.points[finite & (label >= 1) & (label <= 9)]
    plane, _, _ = sac.fit(table, "plane", threshold=0.01, rng=0)
    up = plane.normal if plane.normal @ (-table.mean(axis=0)) > 0 else -plane.normal
    objs = sorted(set((label[finite & (label >= 20)] // 10).tolist()))
    return [cloud.points[finite & (label // 10 == o)] for o in objs], up


@pytest.mark.benchmark(group="CNA, 30k-point single item")
def test_cna_book_vacuum(benchmark, book):
    g = benchmark(plan_cna, book, rng=0)
    assert len(g) and g.info["shape"] == "plane"


@pytest.mark.benchmark(group="CNA, 30k-point single item")
def test_cna_book_vacuum_one_blas_thread(benchmark, book):
    threadpoolctl = pytest.importorskip("threadpoolctl")

    def run():
        with threadpoolctl.threadpool_limits(1):
            return plan_cna(book, rng=0)

    assert len(benchmark(run))


@pytest.mark.benchmark(group="CNA, 30k-point single item")
def test_cna_book_thesis_scoring(benchmark, book):
    assert len(benchmark(plan_cna, book, scoring="thesis", rng=0))


@pytest.mark.benchmark(group="CNA, 30k-point single item")
def test_cna_book_pincher(benchmark, book):
    assert len(benchmark(plan_cna, book, gripper="pincher", rng=0))


@pytest.mark.benchmark(group="CNA, 30k-point single item")
def test_cna_book_stow(benchmark, book):
    assert len(benchmark(plan_cna, book, mode="stow", rng=0))


@pytest.mark.benchmark(group="CNA, 30k-point single item")
def test_cna_lying_can_auto(benchmark, can):
    g = benchmark(plan_cna, can, rng=0)
    assert len(g) and g.info["shape"] == "cylinder"


@pytest.mark.benchmark(group="CNA, real clouds")
def test_cna_haf_pcd2(benchmark):
    cloud = graspkit.read_cloud(DATA / "clouds" / "haf" / "pcd2.pcd")
    assert len(benchmark(plan_cna, cloud, rng=0))


@pytest.mark.benchmark(group="CNA, real clouds")
@pytest.mark.parametrize("index", [0, 1])
def test_cna_osd_test0_box(benchmark, osd_boxes, index):
    segments, up = osd_boxes
    assert len(benchmark(plan_cna, segments[index], up=up, rng=0))
