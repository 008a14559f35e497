"""First-use contracts across planners: one warning per call, too few points is an empty result."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import graspkit
from graspkit.errors import InvalidCloudError, UnitsWarning

METHODS = ["cna", "haf", "agile", "centroid", "clutter"]


@pytest.fixture(scope="module")
def millimetres() -> np.ndarray:
    return np.asarray(graspkit.read_cloud(graspkit.data.sample("pcd2")).points) * 1000.0


@pytest.mark.parametrize("method", ["cna", "agile", "clutter"])
def test_units_warning_once_per_call(millimetres, method) -> None:
    for _ in range(2):  # once per call, every call
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            graspkit.plan_grasps(millimetres, method, rng=0)
        units = [w for w in caught if issubclass(w.category, UnitsWarning)]
        assert len(units) == 1
        assert "millimetres" in str(units[0].message)


@pytest.mark.parametrize("method", [m for m in METHODS if m != "centroid"])
@pytest.mark.parametrize("n", [1, 5])
def test_too_few_points_is_an_empty_result(method, n) -> None:
    pts = np.random.default_rng(0).normal(size=(n, 3)) * 0.01 + [0.0, 0.0, 0.05]
    grasps = graspkit.plan_grasps(pts, method, rng=0)
    assert len(grasps) == 0
    assert grasps.info["reason"]


@pytest.mark.parametrize("method", METHODS)
def test_invalid_cloud_raises(method) -> None:
    with pytest.raises(InvalidCloudError):
        graspkit.plan_grasps(np.zeros((5, 2)), method, rng=0)


def test_bundled_samples_exist_and_read() -> None:
    for name in graspkit.data.samples():
        path = graspkit.data.sample(name)
        assert path.is_file()
        cloud = graspkit.read_cloud(path)
        assert np.isfinite(np.asarray(cloud.points)).all(axis=1).sum() > 1000


def test_unknown_sample_names_the_valid_ones() -> None:
    from graspkit.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="krylon, pcd2, test0"):
        graspkit.data.sample("object")
