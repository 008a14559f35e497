"""HAF on the real haf_grasping clouds: grasps lie on observed geometry."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit

CLOUDS = ["pcd1.pcd", "pcd2.pcd", "pcd3.pcd", "table1_mult_obj_rcs_1428580506606673.pcd"]


@pytest.mark.parametrize("gripper", ["pincher", "wide"])
@pytest.mark.parametrize("name", CLOUDS)
def test_grasps_lie_on_observed_geometry(real_data, name: str, gripper: str) -> None:
    cloud = graspkit.read_cloud(real_data / "clouds" / "haf" / name)
    pts = cloud.points[cloud.finite_mask]
    g = graspkit.plan_grasps(cloud, method="haf", gripper=gripper)
    if gripper == "wide":  # these objects were recorded for a wide hand; the 3.5 cm Pincher may find none
        assert len(g) >= 1, g.reason
    obj = pts[pts[:, 2] > 0.01]  # object points (the table, where present, is z ~ 0)
    spec = graspkit.get_gripper(gripper)
    for k in range(len(g)):
        p, R = g.positions[k], g.poses[k, :3, :3]
        rel = obj - p
        between = (np.abs(rel @ R[:, 0]) <= spec.max_opening / 2) & (np.abs(rel @ R[:, 1]) <= spec.finger_depth / 2 + 0.005)
        # observed points lie between the open fingers, and the fingertips are below their top
        assert between.any(), f"grasp {k} at {p} closes on no observed point"
        assert 0.0 < p[2] < obj[between, 2].max()
        np.testing.assert_allclose(g.approaches[k], [0, 0, -1], atol=1e-12)
        assert abs(g.closings[k, 2]) < 1e-12
