"""AGILE on real clouds: the Krylon can, haf_grasping's pcd1-pcd3 and the OSD test31 cylinders."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit
from graspkit.agile import run_agile
from graspkit.grippers import AGILE_HAND, PINCHER

from ._shapes import points_in_hand


def _closing_points(poses: np.ndarray, points: np.ndarray, geo) -> np.ndarray:
    inv_r = np.swapaxes(poses[:, :3, :3], 1, 2)
    loc = np.einsum("mij,mnj->mni", inv_r, points[None] - poses[:, None, :3, 3])
    return ((np.abs(loc[..., 0]) <= geo.opening / 2) & (np.abs(loc[..., 1]) <= geo.height / 2)
            & (loc[..., 2] <= 0) & (loc[..., 2] >= -geo.length)).sum(1)


def test_krylon_can_with_the_agile_hand(real_data) -> None:
    cloud = graspkit.read_cloud(real_data / "clouds" / "gpd" / "krylon.pcd")
    res = run_agile(cloud, gripper=AGILE_HAND, rng=0, num_samples=600)
    g = res.grasps
    assert len(g) >= 10
    top = g.top(20)
    # the can stands along z in its object frame: hands close across it, their axis along it
    assert np.median(np.abs(top.closings[:, 2])) < 0.3
    np.testing.assert_allclose(np.median(top.widths), 0.056, atol=0.012)
    assert np.all(np.hypot(top.positions[:, 0], top.positions[:, 1]) < 0.028 + AGILE_HAND.max_opening)
    assert (g.meta["handle_id"] >= 0).any()
    assert points_in_hand(g.poses, res.search.hand_points, res.search.hands.geometry).max() == 0


@pytest.mark.parametrize("name", ["pcd1", "pcd2", "pcd3"])
def test_haf_objects(real_data, name) -> None:
    cloud = graspkit.read_cloud(real_data / "clouds" / "haf" / f"{name}.pcd")
    res = run_agile(cloud, gripper=PINCHER, rng=0, num_samples=500, max_approach_angle_deg=90.0)
    g = res.grasps
    assert len(g) > 0, g.reason
    geo = res.search.hands.geometry
    pts = np.asarray(cloud.points)
    pts = pts[np.isfinite(pts).all(1)]
    assert np.all(_closing_points(g.poses, pts, geo) >= 3)  # on observed geometry
    # collision-free against the cloud the hands were checked on (the 5 mm voxel grid of the cloud)
    assert points_in_hand(g.poses, res.search.hand_points, geo).max() == 0
    assert np.all(g.approaches @ np.array([0.0, 0, -1]) >= -1e-9)  # never from below the table


def test_osd_cylinders_in_the_camera_frame(real_data) -> None:
    cloud = graspkit.read_cloud(real_data / "clouds" / "pcl" / "test31.pcd")
    pts = cloud.points
    label = cloud.fields["label"].reshape(-1) // 10
    table = pts[(label == 0) & (cloud.fields["label"].reshape(-1) > 0) & np.isfinite(pts).all(1)]
    centred = table - table.mean(0)
    up = np.linalg.svd(centred[:: max(len(centred) // 5000, 1)], full_matrices=False)[2][2]
    up = up if up @ -table.mean(0) > 0 else -up  # the camera is above the table
    obj = np.isfinite(pts).all(1) & (label >= 2)
    lo, hi = pts[obj].min(0) - 0.05, pts[obj].max(0) + 0.05
    keep = np.isfinite(pts).all(1) & np.all((pts >= lo) & (pts <= hi), axis=1)
    ws = (pts[obj].min(0) - 0.01, pts[obj].max(0) + 0.01)  # grasps over the objects, not the table
    res = run_agile(pts[keep], gripper=PINCHER, up=up, rng=0, num_samples=800, viewpoint=(0.0, 0.0, 0.0),
                    max_approach_angle_deg=90.0, workspace=ws)
    g = res.grasps
    assert len(g) > 0, g.reason
    geo = res.search.hands.geometry
    assert np.all(_closing_points(g.poses, pts[keep], geo) >= 3)  # on observed geometry
    on_object = _closing_points(g.poses, pts[obj], geo) >= 3
    assert on_object[0] and on_object.mean() > 0.8
    assert points_in_hand(g.poses, res.search.hand_points, geo).max() == 0
    assert np.all(g.approaches @ -up >= -1e-9)
