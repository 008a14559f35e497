"""up="auto" and the camera-frame warning (graspkit.cloud.gravity)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import graspkit
from graspkit.cloud.gravity import estimate_up, support_plane
from graspkit.errors import EmptyCloudError, FrameWarning, InvalidParameterError


@pytest.fixture(scope="module")
def test0(real_data):
    return graspkit.read_cloud(real_data / "clouds" / "pcl" / "test0.pcd")


@pytest.fixture(scope="module")
def pcd2(real_data):
    return graspkit.read_cloud(real_data / "clouds" / "haf" / "pcd2.pcd")


def test_estimate_up_on_a_camera_frame_cloud(test0) -> None:
    up = estimate_up(test0)
    assert up.shape == (3,) and np.isclose(np.linalg.norm(up), 1.0)
    # Kinect frame: z forward, y down; the table faces the camera (-z) and points up (-y).
    assert up[1] < -0.5 and up[2] < -0.5
    plane = support_plane(test0)
    assert plane is not None and plane.camera_framed and plane.tilt_deg > 90


def test_default_up_on_camera_frame_warns_once_with_the_fix(test0) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        grasps = graspkit.plan_grasps(test0, "cna", gripper="vacuum", rng=0)
    frame = [w for w in caught if issubclass(w.category, FrameWarning)]
    assert len(frame) == 1
    assert "up='auto'" in str(frame[0].message)
    assert "up_source" not in grasps.info    # only an estimated up is recorded


def test_up_auto_records_what_it_chose(test0) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        grasps = graspkit.plan_grasps(test0, "cna", gripper="vacuum", rng=0, up="auto")
    assert not [w for w in caught if issubclass(w.category, FrameWarning)]
    assert grasps.info["up_source"] == "auto"
    np.testing.assert_allclose(grasps.info["up"], estimate_up(test0))
    assert len(grasps) > 0
    # Approaches go into the object, against the estimated up.
    approach = grasps.poses[0, :3, 2]
    assert float(approach @ np.asarray(grasps.info["up"])) < -0.5


def test_z_up_cloud_does_not_warn(pcd2) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        grasps = graspkit.plan_grasps(pcd2, "cna", gripper="vacuum", rng=0)
    assert not [w for w in caught if issubclass(w.category, FrameWarning)]
    assert len(grasps) > 0


def test_explicit_up_is_recorded_and_not_warned(test0) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        grasps = graspkit.plan_grasps(test0, "cna", gripper="vacuum", rng=0, up=(0.0, 0.0, 1.0))
    assert not [w for w in caught if issubclass(w.category, FrameWarning)]
    assert "up_source" not in grasps.info


def test_auto_without_a_support_plane_raises(pcd2) -> None:
    assert support_plane(pcd2) is None       # the table was removed from pcd2
    with pytest.raises(EmptyCloudError, match="pass up="):
        estimate_up(pcd2)


def test_bad_up_string_raises(pcd2) -> None:
    with pytest.raises(InvalidParameterError, match="'auto'"):
        graspkit.plan_grasps(pcd2, "cna", up="down")
