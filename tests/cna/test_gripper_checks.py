"""CNA's gripper checks (graspkit.cna.gripper_checks)."""

from types import SimpleNamespace

import numpy as np

from graspkit.cna.gripper_checks import gripper_test, tilt_test, tool_geometry
from graspkit.cna.params import CNAParams
from graspkit.grippers import PINCHER, VACUUM


def test_tool_geometry_vacuum_and_pincher():
    p = CNAParams()
    v = tool_geometry(VACUUM, p)
    assert v["seal"] <= v["rim"] and v["tool_radius"] == v["rim"] > 0
    g = tool_geometry(PINCHER, p)
    assert g["margin"] == 0.0 and g["tool_radius"] >= PINCHER.outer_width / 2


def test_tilt_test_pick_threshold_and_stow():
    p = CNAParams()
    c = np.cos(np.deg2rad(p.pick.max_tilt_deg))
    ok, _ = tilt_test(p, np.array([1.0, c + 1e-9, c - 1e-6, -1.0]))
    np.testing.assert_array_equal(ok, [True, True, False, False])
    ok, reason = tilt_test(CNAParams.from_kwargs(mode="stow"), np.array([0.5, 0.01]))
    np.testing.assert_array_equal(ok, [True, False])
    assert "sideways" in reason


def test_gripper_test_vacuum_seal_and_pincher_footprint():
    p = CNAParams()
    v = p.vacuum
    fit = SimpleNamespace(kind="plane")
    st = SimpleNamespace(rms=np.array([0.0, 2 * v.max_patch_rms, np.nan]), step=np.zeros(3), count=np.full(3, 10))
    sup = SimpleNamespace(coverage=np.ones(3), spread=np.ones(3), count=np.array([10, 10, 1]))
    ok, violation, reason = gripper_test(VACUUM, p, fit, st, sup, np.zeros(3))
    np.testing.assert_array_equal(ok, [True, False, False])
    assert violation[0] == 0 and violation[1] > 0 and violation[2] == 1e3 and "seal" in reason
    sup = SimpleNamespace(coverage=np.array([1.0, 0.0, 1.0]), count=np.array([5, 5, 1]))
    ok, violation, reason = gripper_test(PINCHER, p, fit, st, sup, np.zeros(3))
    np.testing.assert_array_equal(ok, [True, False, False])
    assert "footprint" in reason
