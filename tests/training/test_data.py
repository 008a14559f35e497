"""Training-data generation: scenes, candidates, batched labels, height grids."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.evaluate import grasp_outcome
from graspkit.training.data import (
    height_grid,
    label_grasps,
    label_topdown,
    outcome_batch,
    sample_hand_candidates,
    sample_scenes,
    sample_topdown_candidates,
    scene_world,
    topdown_poses,
)
from graspkit.grippers import WIDE_PARALLEL
from graspkit.scene import make_scene
from graspkit.transforms import check_pose


@pytest.fixture(scope="module")
def flashlight_scene():
    return make_scene("flashlight", rng=2)


def _axis_xy(mesh) -> np.ndarray:
    v = mesh.vertices[:, :2] - mesh.vertices[:, :2].mean(axis=0)
    return np.linalg.eigh(v.T @ v)[1][:, -1]


def test_sample_scenes_yields_segments_deterministically():
    a = list(sample_scenes(["crayons", "expo_eraser"], 2, rng=4))
    b = list(sample_scenes(["crayons", "expo_eraser"], 2, rng=4))
    assert len(a) == 2
    for ta, tb in zip(a, b):
        scene, frame, seg, idx = ta
        assert np.array_equal(seg.points, tb.segment.points)
        assert len(seg) >= 50 and 0 <= idx < len(scene.items)
        assert (seg.fields["label"] == scene.items[idx].label).mean() > 0.8  # mostly the target, some leakage
        assert frame.depth.shape == (frame.camera.height, frame.camera.width)
    with pytest.raises(InvalidParameterError):
        list(sample_scenes(["crayons"], 1, clutter=0))


def test_sample_scenes_in_clutter():
    (ts,) = list(sample_scenes(["crayons", "expo_eraser", "robots_dvd"], 1, rng=1, clutter=3))
    assert len(ts.scene.items) == 3
    assert len(ts.segment) >= 50


def test_topdown_labels_across_and_along_a_flashlight(flashlight_scene):
    """A 2.8 cm flashlight: closing across it at its middle lifts; closing along it does not."""
    scene = flashlight_scene
    item = scene.items[0]
    axis = _axis_xy(item.mesh)
    across = np.arctan2(axis[1], axis[0]) + np.pi / 2
    c = item.center_mass[:2]
    xy = np.array([c, c, c + 0.025 * axis])
    roll = np.array([across, across + np.pi / 2, across])
    ok, reasons, z = label_topdown(scene, 0, xy, roll, "pincher")
    assert ok[0], reasons
    assert not ok[1] and reasons[1] == "grasp not feasible"
    assert ok[2]
    top = item.mesh.bounds[1, 2]
    assert np.allclose(z, top - 0.02, atol=2e-3)
    wide = label_topdown(scene, 0, xy[:2], roll[:2], WIDE_PARALLEL)[0]
    assert wide[0]


def test_label_grasps_equals_grasp_outcome(flashlight_scene):
    scene = flashlight_scene
    item = scene.items[0]
    axis = _axis_xy(item.mesh)
    rng = np.random.default_rng(0)
    t = rng.uniform(-0.05, 0.05, 60)
    xy = item.center_mass[:2] + t[:, None] * axis + rng.normal(scale=0.002, size=(60, 2))
    roll = np.arctan2(axis[1], axis[0]) + np.pi / 2 + rng.normal(scale=0.3, size=60)
    poses = topdown_poses(xy, roll, item.mesh.bounds[1, 2] - 0.015)
    world = scene_world(scene, 0)
    ok, reasons = label_grasps(scene, 0, poses, "pincher", world=world)
    assert ok.any() and (~ok).any()
    for i in range(0, 60, 7):
        single = grasp_outcome(scene.items[0].mesh, poses[i], "pincher", scene=scene, item=scene.items[0])
        assert single.success == ok[i] and single.reason == reasons[i]
    full = outcome_batch(scene, 0, poses, "pincher", world=world)
    assert np.array_equal(full.success, ok) and "width_m" in full.metrics


def test_vacuum_labels_on_a_book():
    scene = make_scene("composition_book", rng=0)
    item = scene.items[0]
    top = item.mesh.bounds[1, 2]
    c = item.center_mass[:2]
    xy = np.array([c, c + [0.5, 0.0]])
    poses = topdown_poses(xy, 0.0, top)
    ok, reasons = label_grasps(scene, 0, poses, "vacuum")
    assert ok[0] and not ok[1]


def test_candidates():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.05, 0.05, 500), rng.uniform(-0.02, 0.02, 500), np.full(500, 0.03)])
    xy, roll = sample_topdown_candidates(pts, 100, rng=1)
    assert xy.shape == (100, 2) and roll.shape == (100,)
    steps = np.degrees(roll) / 15.0
    assert np.allclose(steps, np.round(steps)) and roll.max() < np.pi
    hands = sample_hand_candidates(pts, 80, rng=2, max_tilt_deg=30)
    check_pose(hands)
    assert 0 < len(hands) <= 80
    assert (hands[:, 2, 2] <= -np.cos(np.radians(30)) + 1e-9).all()  # approach within 30 deg of down


def test_height_grid_known_cells():
    pts = np.array([[0.0, 0.0, 0.05], [0.004, 0.004, 0.02], [0.015, 0.0, 0.03], [0.3, 0.0, 0.1]])
    g = height_grid(pts, (0.0, 0.0), shape=(4, 4), cell=0.01)
    assert g.shape == (4, 4)
    assert g[2, 2] == pytest.approx(0.05)  # max of the two points in cell (0..1 cm, 0..1 cm)
    assert g[2, 3] == pytest.approx(0.03)
    assert g.sum() == pytest.approx(0.08)  # the far point is outside
    rolled = height_grid(pts, (0.0, 0.0), shape=(4, 4), cell=0.01, roll=np.pi / 2)
    assert rolled[0, 2] == pytest.approx(0.03)  # world +x is the rolled grid's -y (1.5 cells down)
