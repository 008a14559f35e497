"""The minimum-support rule of every planner: too few points is an empty result, bad input raises."""

from __future__ import annotations

import re

import numpy as np
import pytest

import graspkit
from graspkit import agile, baseline, haf
from graspkit._validate import _SUPPORT_SUBSET, SUPPORT_RESOLUTION, support_reason
from graspkit.cloud.types import Cloud
from graspkit.cna import run_cna
from graspkit.cna.params import CNAParams
from graspkit.errors import EmptyCloudError, InvalidCloudError, InvalidParameterError
from graspkit.strategy import clutter

#: Every planner with every gripper it plans for.
COMBOS = [("cna", "vacuum"), ("cna", "pincher"), ("haf", "pincher"), ("haf", "wide"), ("agile", "pincher"),
          ("agile", "agile"), ("centroid", "vacuum"), ("centroid", "pincher"), ("clutter", "vacuum"),
          ("clutter", "pincher")]

#: The minimum each planner states (distinct points).
MINIMUM = {"cna": CNAParams().shape_fit.min_inliers, "haf": haf.MIN_POINTS, "agile": agile.MIN_POINTS,
           "centroid": baseline.MIN_POINTS, "clutter": clutter.MIN_POINTS}

IDS = [f"{m}-{g}" for m, g in COMBOS]


def identical(n: int) -> np.ndarray:
    return np.tile([[0.1, 0.2, 0.5]], (n, 1))


def box_top(n: int = 600, seed: int = 0) -> np.ndarray:
    xy = np.random.default_rng(seed).uniform(-0.04, 0.04, size=(n, 2))
    return np.column_stack([xy, np.full(n, 0.5)])


DEGENERATE = {
    "1 point": (identical(1), 1),
    "2 identical": (identical(2), 1),
    "3 identical": (identical(3), 1),
    "10 identical": (identical(10), 1),
    "2 collinear": (np.array([[0.0, 0.0, 0.5], [0.02, 0.0, 0.5]]), 2),
}


@pytest.mark.parametrize("method,gripper", COMBOS, ids=IDS)
@pytest.mark.parametrize("name", list(DEGENERATE))
def test_degenerate_cloud_is_an_empty_result_naming_count_and_minimum(method, gripper, name):
    pts, distinct = DEGENERATE[name]
    g = graspkit.plan_grasps(pts, method, gripper, rng=0)
    assert len(g) == 0
    found = re.search(r"at least (\d+) distinct points .*got (\d+)", g.reason or "")
    assert found, g.reason
    assert int(found.group(1)) == MINIMUM[method]
    assert int(found.group(2)) == distinct


@pytest.mark.parametrize("method,gripper", COMBOS, ids=IDS)
@pytest.mark.parametrize("cloud", [np.zeros((0, 3)), np.full((5, 3), np.nan), Cloud(np.full((5, 3), np.nan))],
                         ids=["no rows", "all NaN", "Cloud of NaN"])
def test_no_valid_point_raises(method, gripper, cloud):
    with pytest.raises(EmptyCloudError):
        graspkit.plan_grasps(cloud, method, gripper, rng=0)


@pytest.mark.parametrize("method,gripper", COMBOS, ids=IDS)
@pytest.mark.parametrize("pts", [box_top(), identical(3)], ids=["box", "3 identical"])
def test_negative_seed_raises_before_any_support_rule(method, gripper, pts):
    with pytest.raises(InvalidParameterError, match="-1"):
        graspkit.plan_grasps(pts, method, gripper, rng=-1)


@pytest.mark.parametrize("method,gripper", COMBOS, ids=IDS)
def test_unknown_parameter_raises_on_a_tiny_cloud_too(method, gripper):
    with pytest.raises(InvalidParameterError, match="foo"):
        graspkit.plan_grasps(identical(2), method, gripper, rng=0, foo=1)


@pytest.mark.parametrize("method,gripper", COMBOS, ids=IDS)
def test_coordinates_beyond_the_sanity_bound_raise(method, gripper):
    pts = box_top(50) + [1e300, 0.0, 0.0]
    with pytest.raises(InvalidCloudError, match="sanity bound"):
        graspkit.plan_grasps(pts, method, gripper, rng=0)


def _narrow(side_cells: int = 5) -> np.ndarray:
    """A square of side_cells x side_cells distinct points 0.1 mm apart, cell centres (0.4 mm across)."""
    i, j = np.meshgrid(np.arange(side_cells), np.arange(side_cells))
    xy = (np.column_stack([i.ravel(), j.ravel()]) + 0.5) * SUPPORT_RESOLUTION
    return np.column_stack([xy + 0.1, np.full(len(xy), 0.5)])


@pytest.mark.parametrize("method,gripper", [("cna", "vacuum"), ("haf", "pincher"), ("centroid", "vacuum"),
                                            ("clutter", "vacuum")])
def test_cloud_narrower_than_the_minimum_extent_is_empty(method, gripper):
    g = graspkit.plan_grasps(_narrow(), method, gripper, rng=0)
    assert len(g) == 0
    assert re.search(r"at least [\d.]+ mm across, got 0.4 mm", g.reason), g.reason


def test_agile_counts_on_its_voxel_grid_and_checks_the_extent_without_it():
    pts = _narrow()  # 25 points, 0.4 mm across: one 3 mm voxel
    assert "got 1" in graspkit.plan_grasps(pts, "agile", "pincher", rng=0).reason
    g = graspkit.plan_grasps(pts, "agile", "pincher", rng=0, voxel_size=None)
    assert len(g) == 0 and "1 mm across, got 0.4 mm" in g.reason


def test_haf_needs_one_grid_cell_of_extent():
    pts = np.random.default_rng(0).uniform(0.0, 0.005, size=(200, 3)) + [0.0, 0.0, 0.5]  # 5 mm cube
    g = graspkit.plan_grasps(pts, "haf", "wide")
    assert len(g) == 0 and "10 mm across" in g.reason
    g = graspkit.plan_grasps(pts, "haf", "wide", cell_size=0.002)
    assert "across" not in (g.reason or "")


# -- the reproducers of the reliability report -------------------------------------------------------

def test_agile_on_ten_identical_points_names_no_parameter_the_user_did_not_set():
    for gripper in ("pincher", "agile"):
        g = graspkit.plan_grasps(identical(10), "agile", gripper, rng=0)
        assert len(g) == 0
        assert "k must be" not in g.reason and "AGILE needs at least 10 distinct points" in g.reason


@pytest.mark.parametrize("gripper", ["pincher", "wide"])
@pytest.mark.parametrize("n", [1, 2, 3, 10])
def test_haf_on_identical_points_returns_no_grasp(gripper, n):
    g = graspkit.plan_grasps(identical(n), "haf", gripper)
    assert len(g) == 0 and g.reason.startswith("HAF needs")


def test_centroid_rejects_huge_coordinates_and_unknown_keywords():
    with pytest.raises(InvalidCloudError, match="1e\\+300"):
        graspkit.plan_grasps(np.array([[1e300, 0, 0], [1e300, 1e-3, 0], [1e300, 0, 1e-3]]), "centroid")
    with pytest.raises(InvalidParameterError, match="foo"):
        graspkit.plan_grasps(box_top(), "centroid", foo=1)


def test_centroid_on_a_degenerate_cloud_is_empty_and_on_three_points_plans():
    g = graspkit.plan_grasps(identical(7), "centroid")
    assert len(g) == 0 and "got 1" in g.reason and g.method == "centroid" and g.gripper == "vacuum"
    three = np.array([[0.0, 0.0, 0.5], [0.01, 0.0, 0.5], [0.0, 0.01, 0.5]])
    assert len(graspkit.plan_grasps(three, "centroid")) == 1


def test_intermediate_results_of_unsupported_clouds_are_empty_and_consistent():
    pts = identical(10)
    r = run_cna(pts)
    assert len(r.grasps) == 0 and r.grasps.info["n_points"] == 10 and r.shape is None
    h = haf.run_haf(pts, gripper="wide")
    assert len(h.grasps) == 0 and not h.tested.any() and h.tested.shape == h.grids.shape
    a = agile.run_agile(pts, gripper="pincher", rng=0)
    assert len(a.grasps) == 0 and len(a.search.hands) == 0 and len(a.search.frames) == 0
    c = clutter.run_clutter(pts, gripper="vacuum")
    assert len(c.grasps) == 0 and c.foreground.shape == (10,) and not c.foreground.any()


# -- the shared helper --------------------------------------------------------------------------------

def test_support_reason_counts_distinct_cells_and_ignores_nan_rows():
    pts = np.vstack([box_top(5), box_top(5), np.full((3, 3), np.nan)])  # 5 distinct points, each twice
    assert support_reason(pts, min_points=5) is None
    msg = support_reason(pts, min_points=6, planner="X")
    assert msg == "X needs at least 6 distinct points (on a 0.1 mm grid), got 5"
    # points 0.01 mm apart share a 0.1 mm cell
    close = np.array([[0.0, 0.0, 0.0], [1e-5, 0.0, 0.0], [2e-5, 0.0, 0.0]]) + 0.01
    assert "got 1" in support_reason(close, min_points=2)
    assert support_reason(close, min_points=2, resolution=1e-6) is None


def test_support_reason_extent_is_the_longest_bounding_box_side():
    pts = np.array([[0.0, 0.0, 0.0], [0.003, 0.0, 0.0], [0.0, 0.001, 0.0]])
    assert support_reason(pts, min_points=3, min_extent=0.003) is None
    assert "at least 3.5 mm across, got 3 mm" in support_reason(pts, min_points=3, min_extent=0.0035)


def test_support_reason_counts_in_full_when_the_strided_subset_is_degenerate():
    pts = np.random.default_rng(1).uniform(0, 0.1, size=(100_000, 3))
    pts[::-(-len(pts) // _SUPPORT_SUBSET)] = pts[0]  # every row of the strided subset the same point
    assert support_reason(pts, min_points=1000, min_extent=0.05) is None
    pts[:] = pts[0]
    assert "got 1" in support_reason(pts, min_points=2)


@pytest.mark.parametrize("kw", [{"min_points": 0}, {"min_points": 2.5}, {"min_points": 3, "min_extent": -1.0},
                                {"min_points": 3, "resolution": 0.0}, {"min_points": 3, "resolution": np.nan}])
def test_support_reason_validates_its_arguments(kw):
    with pytest.raises(InvalidParameterError):
        support_reason(box_top(), **kw)
