"""Benchmark: AGILE end to end on six real clouds, beside the C++ GPD's whole-process times.

Each run is ``graspkit.plan_grasps(cloud, method="agile", ...)`` from the loaded cloud to the
ranked grasps: voxel filter, normals, samples (one per 8 mm cube), Taubin frames, hand search
(surface and top-down approaches), antipodal counts, grasp images + HOG, SVM, handles, the
robust ranking.  ``num_samples`` is the same for every cloud (2000, the agile_grasp default).
The Krylon can (object frame) uses the 9 cm agile_grasp hand, the others the Pincher.  GPD's
whole-process wall times on this machine kind (2 cores), from the issue: at its default 30
samples 1.43, 1.44, 0.98, 1.10, 0.35 and 2.34 s; at 2000 samples 49, 46, 24, 32, 2.8 and 25 s.
``extra_info`` holds the hands found, classified (described and scored by the SVM) and
returned beside each time.

A second group compares the two HOG implementations on one batch of grasp images:
the batched NumPy one (kept) and scikit-image's ``hog`` image by image.

Run with ``pytest benchmarks/bench_agile.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspkit
from graspkit.agile.descriptors import grasp_images, hog_batch, hog_skimage
from graspkit.agile.detect import find_hands

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "clouds"

#: name -> (file, gripper, GPD whole-process seconds at its default 30 samples, from the issue)
CLOUDS = {
    "krylon": ("gpd/krylon.pcd", "agile", 1.43),
    "pcd1": ("haf/pcd1.pcd", "pincher", 1.44),
    "pcd2": ("haf/pcd2.pcd", "pincher", 0.98),
    "pcd11": ("haf/pcd11.pcd", "pincher", 1.10),
    "plastic_mug2": ("haf/plastic_mug2.pcd", "pincher", 0.35),
    "table1_mult_obj": ("haf/table1_mult_obj_rcs_1428580506606673.pcd", "pincher", 2.34),
}
NUM_SAMPLES = 2000


@pytest.mark.parametrize("name", list(CLOUDS))
@pytest.mark.benchmark(group="agile end to end, 2000 samples")
def test_agile_end_to_end(benchmark, name) -> None:
    path, gripper, gpd_s = CLOUDS[name]
    cloud = graspkit.read_cloud(DATA / path)
    graspkit.plan_grasps(cloud, method="agile", gripper=gripper, rng=0, num_samples=NUM_SAMPLES)  # warm-up
    grasps = benchmark.pedantic(graspkit.plan_grasps, args=(cloud,),
                                kwargs=dict(method="agile", gripper=gripper, rng=0, num_samples=NUM_SAMPLES),
                                rounds=3, iterations=1)
    benchmark.extra_info.update(gpd_30_samples_s=gpd_s, points=len(cloud), returned=len(grasps),
                                hands=grasps.info.get("n_candidates"), classified=grasps.info.get("n_classified"),
                                handles=grasps.info.get("n_handles"),
                                timing={k: round(v, 4) for k, v in grasps.info.get("timing", {}).items()})
    assert grasps.info["n_samples"] <= NUM_SAMPLES


@pytest.fixture(scope="module")
def images() -> np.ndarray:
    cloud = graspkit.read_cloud(DATA / "haf" / "pcd1.pcd")
    search = find_hands(cloud, graspkit.get_gripper("pincher"), up=np.array([0.0, 0, 1]),
                        rng=np.random.default_rng(0))
    return grasp_images(search.hands.take(np.arange(min(2000, len(search.hands)))))


@pytest.mark.benchmark(group="agile HOG of 2000 grasp images")
def test_hog_numpy_batched(benchmark, images) -> None:
    out = benchmark(hog_batch, images)
    assert out.shape[0] == len(images)


@pytest.mark.benchmark(group="agile HOG of 2000 grasp images")
def test_hog_skimage(benchmark, images) -> None:
    out = benchmark.pedantic(hog_skimage, args=(images,), rounds=3, iterations=1)
    np.testing.assert_allclose(out, hog_batch(images), atol=1e-5)
