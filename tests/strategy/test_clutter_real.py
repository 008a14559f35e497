"""Clutter mode on the real ARC'17 bin frame (SR300 depth): a grasp on every item it can see."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

import graspkit
from graspkit.cloud.filters import voxel_grid
from graspkit.cloud.io import cloud_from_depth, read_depth_image
from graspkit.cloud.segment import euclidean_clusters
from graspkit.workspace import Tote

# The bin in the world frame of camera-0.pose.txt, from the empty-bin frame (background-0.depth.png):
# graspkit.strategy.clutter_tote.find_support's floor normal, the walls at x = 0.627 m, y = 0.02 m and
# y = 0.396 m (its face leans in: 0.383 m low down), the floor's far end at x = 1.186 m, rounded to 5 mm
# and 1 cm in from each wall.
BIN_UP = (-0.0615, 0.0625, 0.9962)
BIN = Tote(inner_size=(0.54, 0.33, 0.20), origin=(0.906, 0.208, -0.2695), east=(1.0, 0.0, 0.0), name="arc2017_bin")


@pytest.fixture(scope="module")
def bin_frame(real_data):
    d = real_data / "rgbd" / "arc2017_princeton_bin"
    K = np.loadtxt(d / "camera-0.intrinsics.txt")
    pose = np.loadtxt(d / "camera-0.pose.txt")
    cloud = cloud_from_depth(d / "input-0.depth.png", K, depth_scale=1e-4, cam2world=pose)
    # ground truth for the test only: pixels at least 8 mm in front of the empty bin, inside it
    depth = read_depth_image(d / "input-0.depth.png").astype(float).reshape(-1)
    empty = read_depth_image(d / "background-0.depth.png").astype(float).reshape(-1)
    up = np.array(BIN_UP) / np.linalg.norm(BIN_UP)
    fresh = (depth > 0) & (empty > 0) & (empty - depth > 80)
    inside = BIN.inside(np.nan_to_num(cloud.points, nan=1e3), up, floor_margin=0.006, wall_margin=0.015)
    vox = voxel_grid(cloud.points[fresh & inside], 0.005)
    lab = euclidean_clusters(vox.points, 0.015, 30)
    items = [vox.points[lab == k] for k in range(int(lab.max()) + 1)]
    items = [it for it in items if ((it - BIN.origin) @ up).max() > 0.02]  # not floor noise
    items = [items[i] for i in np.argsort([-len(it) for it in items], kind="stable")]
    # the glass (the smallest) is more than its foot: the foot's upper rim and the bowl's rim are a few
    # points each, higher up, within 5 cm across
    foot = items[-1]
    small = euclidean_clusters(vox.points, 0.015, 3)
    for k in set(small[(lab < 0) & (small >= 0)]):
        piece = vox.points[small == k]
        d = piece.mean(axis=0) - foot.mean(axis=0)
        if np.linalg.norm(d - (d @ up) * up) < 0.05:
            items[-1] = np.concatenate([items[-1], piece])
    return cloud, up, items


def _covered(grasps, items, radius=0.015):
    return [bool(np.isfinite(cKDTree(it).query(grasps.positions, distance_upper_bound=radius)[0]).any())
            for it in items]


def test_the_bin_frame_has_the_visible_items(bin_frame):
    _, up, items = bin_frame
    # the whisk, the scissors, the flashlight and the glass (its foot and a few rim points; the bowl is transparent)
    assert len(items) == 4
    assert len(items[0]) > 1000  # the whisk
    h = (items[3] - BIN.origin) @ up
    assert h.max() > 0.07 and np.count_nonzero(h > 0.06) < 40  # the foot's upper rim: a few points, high up


def test_grasps_on_every_item_with_the_bin_as_workspace(bin_frame):
    cloud, up, items = bin_frame
    grasps = graspkit.plan_grasps(cloud, method="clutter", up=up, workspace=BIN, rng=0)
    assert len(grasps) and grasps.info["support"] == "workspace"
    assert all(_covered(grasps, items)), _covered(grasps, items)
    # the glass is reached on the pieces too small to be a surface (its rims), from above
    on_glass = np.isfinite(cKDTree(items[3]).query(grasps.positions, distance_upper_bound=0.015)[0])
    assert set(grasps.meta["surface_kind"][on_glass]) & {"peak"}
    assert np.all(grasps.approaches[on_glass] @ up < -0.9)
    assert np.all((grasps.meta["p_success"] >= 0) & (grasps.meta["p_success"] <= 1))
    # never on the floor or the walls: every grasp point is inside the bin, above its floor
    h = (grasps.positions - BIN.origin) @ up
    assert np.all(h > 0.006) and BIN.inside(grasps.positions, up).all()


def test_grasps_on_every_item_with_the_walls_found(bin_frame):
    cloud, _, items = bin_frame
    grasps = graspkit.plan_grasps(cloud, method="clutter", rng=0)  # the defaults: no workspace, up = +z
    assert len(grasps) and grasps.info["support"] == "planes"
    assert all(_covered(grasps, items)), _covered(grasps, items)
    up = np.array(BIN_UP) / np.linalg.norm(BIN_UP)
    assert BIN.inside(grasps.positions, up, floor_margin=0.003).all()
