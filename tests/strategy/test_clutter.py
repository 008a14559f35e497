"""Clutter mode: background removal, Euclidean clusters, surfaces and ranked grasps over a whole tote."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import graspkit
from graspkit.errors import InvalidParameterError
from graspkit.strategy.clutter import (ClutterParams, euclidean_clusters, extract_surfaces, remove_background,
                                       run_clutter)


def _box_top(center: tuple[float, float], size: tuple[float, float], z: float, step: float = 0.003) -> np.ndarray:
    xs = np.arange(-size[0] / 2, size[0] / 2 + 1e-9, step)
    ys = np.arange(-size[1] / 2, size[1] / 2 + 1e-9, step)
    gx, gy = np.meshgrid(xs, ys)
    return np.c_[gx.ravel() + center[0], gy.ravel() + center[1], np.full(gx.size, z)]


def _synthetic_tote(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Floor + two walls of the ARC tote and two box tops; labels 0 (tote), 1 and 2."""
    floor = np.c_[rng.uniform(-0.3, 0.3, (6000, 2)) * [1.0, 0.65], np.zeros(6000)]
    wall = np.c_[np.full(1500, 0.3), rng.uniform(-0.195, 0.195, 1500), rng.uniform(0, 0.33, 1500)]
    wall2 = np.c_[rng.uniform(-0.3, 0.3, 1500), np.full(1500, -0.195), rng.uniform(0, 0.33, 1500)]
    a = _box_top((-0.12, 0.0), (0.10, 0.08), 0.06)
    b = _box_top((0.12, 0.05), (0.07, 0.09), 0.11)
    pts = np.concatenate([floor, wall, wall2, a, b])
    pts += rng.normal(scale=0.0005, size=pts.shape)
    labels = np.concatenate([np.zeros(9000, int), np.ones(len(a), int), np.full(len(b), 2)])
    return pts, labels


@pytest.mark.parametrize("background", ["tote", "auto"])
def test_tote_background_keeps_only_items(background: str) -> None:
    pts, labels = _synthetic_tote(np.random.default_rng(0))
    keep = remove_background(pts, params=ClutterParams(background=background), rng=0)
    assert np.all(labels[keep] > 0)
    assert np.mean(keep[labels > 0]) > 0.9


def test_plane_background_removes_floor_and_walls() -> None:
    pts, labels = _synthetic_tote(np.random.default_rng(1))
    keep = remove_background(pts, params=ClutterParams(background="planes"), rng=0)
    assert np.mean(keep[labels == 0]) < 0.05
    assert np.mean(keep[labels > 0]) > 0.8


def test_nan_rows_are_never_foreground() -> None:
    pts, _ = _synthetic_tote(np.random.default_rng(2))
    pts[::7] = np.nan
    keep = remove_background(pts, params=ClutterParams(background="none"))
    assert not keep[::7].any() and keep[1::7].all()


@settings(max_examples=15, deadline=None)
@given(st.integers(2, 5), st.integers(0, 10_000))
def test_euclidean_clusters_separate_blobs(k: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    centres = np.arange(k)[:, None] * np.array([0.2, 0.0, 0.0])
    sizes = rng.integers(20, 60, size=k)
    pts = np.concatenate([c + rng.uniform(-0.01, 0.01, (n, 3)) for c, n in zip(centres, sizes)])
    truth = np.repeat(np.arange(k), sizes)
    lab = euclidean_clusters(pts, 0.02)
    assert len(np.unique(lab)) == k
    # same partition as the truth, and label 0 is the largest cluster
    for j in range(k):
        assert len(np.unique(lab[truth == j])) == 1
    assert np.count_nonzero(lab == 0) == sizes.max()
    small = euclidean_clusters(pts, 0.02, min_points=int(sizes.max()) + 1)
    assert np.all(small == -1)


def test_surfaces_are_one_per_box_top_highest_first() -> None:
    pts, labels = _synthetic_tote(np.random.default_rng(3))
    surfaces = extract_surfaces(pts, rng=0)
    assert len(surfaces) == 2
    assert [s.kind for s in surfaces] == ["plane", "plane"]
    assert surfaces[0].top > surfaces[1].top
    assert set(np.unique(labels[surfaces[0].indices])) == {2}
    assert set(np.unique(labels[surfaces[1].indices])) == {1}


def test_plan_grasps_clutter_ranks_grasps_over_both_items() -> None:
    pts, _ = _synthetic_tote(np.random.default_rng(4))
    grasps = graspkit.plan_grasps(pts, method="clutter", gripper="vacuum", rng=0)
    assert len(grasps) >= 2
    assert np.all(np.diff(grasps.scores) <= 1e-12)
    assert "cna+vacuum" in set(grasps.meta["source"]) and set(grasps.meta["source"]) <= {"cna+vacuum", "topdown+vacuum"}
    assert set(grasps.meta["surface"]) == {0, 1}
    # the best grasp sits on a box top; all approach downwards
    assert min(abs(grasps.positions[0, 2] - 0.11), abs(grasps.positions[0, 2] - 0.06)) < 0.005
    assert np.all(grasps.approaches[:, 2] < -0.9)
    # nothing rises beside either box top: no grasp is held back as covered
    assert np.all(grasps.meta["above"] < 0.01)
    assert grasps.info["timings"]["total"] > 0


def test_both_grippers_are_tagged_per_grasp() -> None:
    pts, _ = _synthetic_tote(np.random.default_rng(5))
    grasps = graspkit.plan_grasps(pts, method="clutter", gripper=("vacuum", "wide"), rng=0)
    assert grasps.gripper == "mixed" and grasps.info["grippers"] == ["vacuum", "wide"]
    assert set(grasps.meta["gripper"]) == {"vacuum", "wide"}
    assert np.all((grasps.meta["p_success"] >= 0) & (grasps.meta["p_success"] <= 1))
    # the same through the keyword, and the default pair
    again = graspkit.plan_grasps(pts, method="clutter", grippers=("vacuum", "wide"), rng=0)
    np.testing.assert_allclose(again.poses, grasps.poses)
    assert graspkit.plan_grasps(pts, method="clutter", rng=0).info["grippers"] == ["vacuum", "pincher"]
    assert np.all(grasps.meta["source"] == grasps.meta["planner"] + "+" + grasps.meta["gripper"])


def test_whole_cloud_planners_run_or_are_reported_skipped() -> None:
    pts, _ = _synthetic_tote(np.random.default_rng(6))
    res = run_clutter(pts, gripper="pincher", planners=("cna", "haf", "agile"), rng=0,
                      agile_params={"num_samples": 200})
    for name in ("haf", "agile"):
        ran = name in set(res.grasps.meta.get("planner", [])) if len(res.grasps) else False
        assert ran or name in res.skipped or name in res.timings


def test_empty_tote_gives_no_grasp_with_reason() -> None:
    pts, labels = _synthetic_tote(np.random.default_rng(7))
    grasps = graspkit.plan_grasps(pts[labels == 0], method="clutter", rng=0)
    assert len(grasps) == 0 and "item" in grasps.reason


def test_bad_parameters_raise() -> None:
    with pytest.raises(InvalidParameterError, match="planners"):
        ClutterParams(planners=("cnn",))
    with pytest.raises(InvalidParameterError, match="background"):
        ClutterParams(background="floor")
    with pytest.raises(InvalidParameterError, match="voxel_size"):
        ClutterParams(voxel_size=0.0)
    with pytest.raises(InvalidParameterError, match="unknown clutter"):
        graspkit.plan_grasps(np.zeros((20, 3)) + np.arange(20)[:, None] * 0.01, method="clutter", colour=True)


def test_rendered_tote_grasps_cover_several_items() -> None:
    from graspkit.scene import make_scene, render
    from graspkit.experiments.pick_step import touched_item

    scene = make_scene(["expo_eraser", "crayons", "composition_book"], rng=3, clutter=True)
    frame = render(scene, rng=3)
    grasps = graspkit.plan_grasps(frame.cloud, method="clutter", gripper="vacuum", rng=0)
    assert len(grasps) > 0
    touched = {touched_item(scene, frame, p) for p in grasps.poses}
    assert len(touched - {None}) >= 2


def test_a_grasp_under_an_overhang_is_dropped() -> None:
    pts, labels = _synthetic_tote(np.random.default_rng(9))
    free = graspkit.plan_grasps(pts, method="clutter", gripper="vacuum", planners=("cna",), rng=0)
    on_a = np.linalg.norm(free.positions[:, :2] - [-0.12, 0.0], axis=1) < 0.06
    assert on_a.any()
    # a bar 7 cm above the lower box, across it: the cup's shaft would sweep through it
    bar = np.c_[np.linspace(-0.2, -0.04, 80), np.zeros(80), np.full(80, 0.13)]
    bar = np.concatenate([bar + [0.0, dy, 0.0] for dy in np.linspace(-0.03, 0.03, 13)])
    blocked = graspkit.plan_grasps(np.concatenate([pts, bar]), method="clutter", gripper="vacuum",
                                   planners=("cna",), rng=0)
    low = blocked.positions[:, 2] < 0.1  # not the grasps on the bar itself
    assert not (np.linalg.norm(blocked.positions[low, :2] - [-0.12, 0.0], axis=1) < 0.02).any()
    assert blocked.info["dropped"].get("cup", 0) + blocked.info["dropped"].get("body", 0) > 0
    # the same bar given as a known obstacle instead of in the frame
    known = graspkit.plan_grasps(pts, method="clutter", gripper="vacuum", planners=("cna",), rng=0, obstacles=bar)
    assert not (np.linalg.norm(known.positions[:, :2] - [-0.12, 0.0], axis=1) < 0.02).any()


def test_failed_spot_rules_out_its_gripper_on_that_surface() -> None:
    pts, _ = _synthetic_tote(np.random.default_rng(8))
    first = graspkit.plan_grasps(pts, method="clutter", grippers=("vacuum", "wide"), planners=("cna", "topdown"), rng=0)
    spot = first.positions[0]
    assert first.meta["gripper"][0] == "vacuum"
    again = graspkit.plan_grasps(pts, method="clutter", grippers=("vacuum", "wide"), planners=("cna", "topdown"),
                                 rng=0, avoid=((tuple(spot), "vacuum"),))
    surf = first.meta["surface"][0]
    on = again.meta["surface"] == surf
    assert on.any() and set(again.meta["gripper"][on]) == {"wide"}
    assert again.meta["deferred"][on].all() and not again.meta["deferred"][~on].any()
    # the other surface comes first now
    assert again.meta["surface"][0] != surf


def _stack(rng: np.random.Generator) -> np.ndarray:
    """The ARC tote's floor and a wall, a large flat box (20 x 16 cm, 4 cm high) and a small box on it."""
    floor = np.c_[rng.uniform(-0.3, 0.3, (6000, 2)) * [1.0, 0.65], np.zeros(6000)]
    wall = np.c_[np.full(1500, 0.3), rng.uniform(-0.195, 0.195, 1500), rng.uniform(0, 0.33, 1500)]
    big = _box_top((-0.05, 0.0), (0.20, 0.16), 0.04)
    big = big[~((np.abs(big[:, 0] + 0.05) < 0.035) & (np.abs(big[:, 1]) < 0.03))]  # hidden under the small box
    small = _box_top((-0.05, 0.0), (0.07, 0.06), 0.075)
    pts = np.concatenate([floor, wall, big, small])
    return pts + rng.normal(scale=0.0005, size=pts.shape)


def test_the_top_of_the_pile_comes_first() -> None:
    pts = _stack(np.random.default_rng(3))
    grasps = graspkit.plan_grasps(pts, method="clutter", gripper="vacuum", planners=("cna", "topdown"), rng=0)
    assert len(grasps)
    # the small box on top is picked first: the big box's grasps beside it are held back
    assert grasps.positions[0, 2] == pytest.approx(0.075, abs=0.005)
    low = grasps.positions[:, 2] < 0.05
    near = low & (np.abs(grasps.positions[:, 0] + 0.05) < 0.06) & (np.abs(grasps.positions[:, 1]) < 0.05)
    assert near.any() and np.all(grasps.meta["above"][near] > 0.02)
    assert np.all(grasps.meta["above"][~low] < 0.01)
    # without the pile order, the covered box may come first
    flat = graspkit.plan_grasps(pts, method="clutter", gripper="vacuum", planners=("cna", "topdown"), rng=0,
                                cover_weight=0.0)
    assert grasps.scores[near].max() < flat.scores[np.abs(flat.positions[:, 2] - 0.04) < 0.005].max()


def test_pile_map_measures_the_rise_beside_a_point() -> None:
    from graspkit.strategy.clutter_pile import height_above

    rng = np.random.default_rng(0)
    low = np.c_[rng.uniform(0, 0.2, (500, 2)), np.full(500, 0.02)]
    box = np.c_[rng.uniform(0.1, 0.15, (200, 2)), np.full(200, 0.08)]
    got = height_above(np.r_[low, box], [[0.05, 0.05, 0.02], [0.09, 0.12, 0.02], [0.12, 0.12, 0.08], [1.0, 1.0, 0.0]],
                       (0.0, 0.0, 1.0), 0.0, radius=0.03)
    assert got == pytest.approx([0.0, 0.06, 0.0, 0.0], abs=1e-9)


def test_a_face_cut_apart_by_what_lies_on_it_is_one_face() -> None:
    from graspkit.strategy.clutter_pile import PileMap, merge_faces

    rng = np.random.default_rng(1)
    floor = np.c_[rng.uniform(-0.3, 0.3, (6000, 2)), np.zeros(6000)]
    floor = floor[~((floor[:, 0] > -0.16) & (floor[:, 0] < 0.16) & (np.abs(floor[:, 1]) < 0.14))]
    left = _box_top((-0.11, 0.0), (0.10, 0.28), 0.04)  # a binder's cover, 32 x 28 cm, 4 cm high,
    right = _box_top((0.11, 0.0), (0.10, 0.28), 0.04)  # seen on both sides of a box lying on it
    on_top = _box_top((0.0, 0.0), (0.12, 0.28), 0.09)
    apart = _box_top((0.25, 0.0), (0.06, 0.06), 0.04)  # another item of the same height, the floor between
    apart_floor = np.c_[rng.uniform(0.16, 0.22, (800, 1)), rng.uniform(-0.03, 0.03, (800, 1)), np.zeros((800, 1))]
    frame = PileMap(np.concatenate([floor, left, right, on_top, apart, apart_floor]), np.array([0.0, 0.0, 1.0]), 0.0,
                    radius=0.0)
    ids = merge_faces([left, right, apart], frame)
    assert ids[0] == ids[1] and ids[2] != ids[0]
    # the right piece and the other item are close enough to be one face, but the floor shows between them
    assert len(set(merge_faces([right, apart], frame))) == 2
    # not coplanar: the box on top is its own face
    assert len(set(merge_faces([left, on_top], frame))) == 2


def test_pieces_too_small_for_a_surface_are_peaks_highest_first() -> None:
    from graspkit.strategy.clutter_topdown import peak_regions

    rim = np.c_[np.linspace(0.0, 0.02, 30), np.zeros(30), np.full(30, 0.08)]  # a rim: 5 voxels of 5 mm
    low = rim + [0.2, 0.0, -0.05]
    top = _box_top((-0.2, 0.0), (0.06, 0.06), 0.05)  # a box top: far more voxels than a surface needs
    pts = np.concatenate([rim, low, top])
    got = peak_regions(pts, pts[:, 2], voxel=0.005, tolerance=0.0095, min_voxels=3, max_voxels=15)
    assert len(got) == 2
    assert got[0][:, 2].max() == pytest.approx(0.08) and got[1][:, 2].max() == pytest.approx(0.03)
    assert len(peak_regions(pts, pts[:, 2], voxel=0.005, tolerance=0.0095, max_regions=1)) == 1
