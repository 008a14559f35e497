"""The plan_grasps dispatcher, the registry, grippers and the centroid baseline."""

from __future__ import annotations

import sys
import subprocess

import numpy as np
import pytest

import graspkit
from graspkit.errors import InvalidParameterError, UnknownGripperError, UnknownMethodError, InvalidCloudError
from graspkit.grippers import PINCHER, VACUUM, GripperSpec, get_gripper


def box_top(n: int = 2000, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.05, 0.05, size=(n, 2))
    return np.column_stack([xy, np.full(n, 0.1)])


def test_import_is_light() -> None:
    code = "import sys, graspkit; print(','.join(m for m in ('scipy','sklearn','trimesh','pinocchio','matplotlib') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_unknown_method_lists_known() -> None:
    with pytest.raises(UnknownMethodError, match="known"):
        graspkit.plan_grasps(box_top(), method="nope")


def test_centroid_baseline_top_down() -> None:
    g = graspkit.plan_grasps(box_top(), method="centroid", gripper="vacuum")
    assert len(g) == 1
    np.testing.assert_allclose(g[0].approach, [0, 0, -1], atol=1e-12)
    assert abs(g[0].position[2] - 0.1) < 1e-9
    assert np.linalg.norm(g[0].position[:2]) < 0.01


def test_up_is_respected_and_validated() -> None:
    pts = box_top()[:, [2, 0, 1]]  # the box top now faces +x
    g = graspkit.plan_grasps(pts, method="centroid", up=(1, 0, 0))
    np.testing.assert_allclose(g[0].approach, [-1, 0, 0], atol=1e-12)
    with pytest.raises(InvalidParameterError, match="up"):
        graspkit.plan_grasps(pts, method="centroid", up=(0, 0, 0))
    with pytest.raises(InvalidParameterError, match="rng"):
        graspkit.plan_grasps(pts, method="centroid", rng="seed")


def test_bad_points_raise_typed_errors() -> None:
    with pytest.raises(InvalidCloudError, match="transpose"):
        graspkit.plan_grasps(box_top().T, method="centroid")


def test_register_custom_planner() -> None:
    def mine(cloud, *, gripper, up, rng, **params):
        return graspkit.Grasps.from_poses(np.eye(4)[None], [params.get("s", 1.0)], method="mine", gripper=gripper.name)

    graspkit.register_planner("mine_test", mine)
    g = graspkit.plan_grasps(box_top(), method="mine_test", gripper="vacuum", s=3.0)
    assert g[0].score == 3.0 and g.gripper == "vacuum"
    assert "mine_test" in graspkit.available_planners()


def test_grippers() -> None:
    assert PINCHER.max_opening == pytest.approx(0.035) and PINCHER.finger_length == pytest.approx(0.35)
    assert VACUUM.cup_outer_diameter == pytest.approx(0.035) and VACUUM.cup_inner_diameter == pytest.approx(0.02)
    assert VACUUM.tool_length == pytest.approx(0.30)
    assert get_gripper("SUCTION") is VACUUM and get_gripper(PINCHER) is PINCHER
    with pytest.raises(UnknownGripperError, match="known"):
        get_gripper("claw")
    with pytest.raises(InvalidParameterError, match="max_opening"):
        GripperSpec(name="bad", kind="parallel", max_opening=0.0)
    custom = PINCHER.with_(max_opening=0.05, name="pincher5")
    assert custom.max_opening == 0.05 and custom.outer_width == pytest.approx(0.07)


def test_get_planner_is_public_and_clutter_registered_without_importing_strategy():
    code = ("import sys, graspkit; from graspkit.planners import get_planner; "
            "assert 'graspkit.strategy' not in sys.modules; "
            "assert 'clutter' in graspkit.available_planners(); "
            "f = get_planner('CLUTTER'); assert f.__name__ == 'plan_clutter'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_registry_module_does_not_name_strategy():
    import inspect

    import graspkit.planners

    source = inspect.getsource(graspkit.planners)
    assert "strategy.clutter" not in source and "plan_clutter" not in source
