"""CNA on real clouds: haf_grasping's pcd2.pcd and the PCL/OSD test0.pcd boxes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

import graspkit
from graspkit.cloud import sac
from graspkit.cna import plan_cna

#: Tolerance on the RMS of the raw points under the cup to their plane (m): sensor noise + sag.
PATCH_RMS_TOL = 0.003
#: Every grasp must lie this close to an observed point (m).
ON_SURFACE_TOL = 0.005


def _raw_patch_rms(points: np.ndarray, grasps: graspkit.Grasps, radius: float = 0.01375,
                   height: float = 0.0175) -> np.ndarray:
    """RMS plane residual of the raw points under each grasp's lip contour (computed here, not by CNA).

    The patch is the cylinder of the lip's mid contour (1.375 cm: between the 2 cm hole and the
    3.5 cm rim) around the tool axis, 1.75 cm high either side, so a step under the lip counts.
    """
    tree = cKDTree(points)
    out = []
    for pose in grasps.poses:
        p, a = pose[:3, 3], pose[:3, 2]
        cand = points[tree.query_ball_point(p, np.hypot(radius, height))]
        off = cand - p
        lateral = np.linalg.norm(off - np.outer(off @ a, a), axis=1)
        patch = cand[(lateral <= radius) & (np.abs(off @ a) <= height)]
        c = patch - patch.mean(axis=0)
        out.append(np.sqrt(np.linalg.eigvalsh(c.T @ c / len(c))[0]))
    return np.array(out)


def _check(points, grasps, up, gripper):
    assert len(grasps), grasps.reason
    # the contact is on the observed surface (the Pincher's TCP goes pinch_depth deeper, along z)
    d, _ = cKDTree(points).query(grasps.meta["contact"])
    assert d.max() <= ON_SURFACE_TOL
    depth = np.einsum("mi,mi->m", grasps.positions - grasps.meta["contact"], grasps.approaches)
    # the Pincher's soft pinch goes at most soft_max_depth (2 cm) down, along an approach within 45 deg of -up
    assert np.all((depth >= -1e-9) & (depth <= (0.02 / np.cos(np.pi / 4) if gripper == "pincher" else 0.0) + 1e-9))
    assert np.all(np.degrees(np.arccos(-(grasps.approaches @ up))) <= 45 + 1e-6)  # pick mode tilt limit
    if gripper == "vacuum":
        assert _raw_patch_rms(points, grasps).max() <= PATCH_RMS_TOL


@pytest.mark.parametrize("gripper", ["vacuum", "pincher"])
def test_haf_pcd2(real_data, gripper):
    cloud = graspkit.read_cloud(real_data / "clouds" / "haf" / "pcd2.pcd")  # robot frame, z up
    g = plan_cna(cloud, gripper=gripper, rng=0)
    _check(cloud.points, g, np.array([0.0, 0.0, 1.0]), gripper)


@pytest.fixture(scope="module")
def osd_boxes(real_data):
    """The labelled object segments of test0.pcd, and ``up`` from the table plane (camera frame)."""
    cloud = graspkit.read_cloud(real_data / "clouds" / "pcl" / "test0.pcd")
    label = cloud.fields["label"].astype(int).reshape(-1)
    finite = cloud.finite_mask
    table = cloud.points[finite & (label >= 1) & (label <= 9)]
    plane, _, _ = sac.fit(table, "plane", threshold=0.01, rng=0)
    up = plane.normal if plane.normal @ (-table.mean(axis=0)) > 0 else -plane.normal  # toward the camera
    objects = sorted(set((label[finite & (label >= 20)] // 10).tolist()))
    segments = {o: cloud.points[finite & (label // 10 == o)] for o in objects}
    return segments, up


@pytest.mark.parametrize("gripper", ["vacuum", "pincher"])
def test_osd_test0_boxes(osd_boxes, gripper):
    segments, up = osd_boxes
    assert len(segments) >= 2
    for obj, pts in segments.items():
        g = plan_cna(pts, gripper=gripper, up=up, rng=0)
        _check(pts, g, up, gripper)
        # a box top seen by a Kinect: the best approach is nearly along -up
        assert np.degrees(np.arccos(-(g[0].approach @ up))) < 10


def test_osd_boxes_in_stow_mode_are_planar(osd_boxes):
    segments, up = osd_boxes
    for pts in segments.values():
        g = plan_cna(pts, up=up, mode="stow", rng=0)
        assert len(g) and np.all(g.meta["wall"] == 0)
