"""The support under an item: from its segment, or from the rest of the frame around it."""

import numpy as np
import pytest

from graspkit import plan_grasps
from graspkit.collision import ObstacleIndex
from graspkit.robust import RobustParams
from graspkit.robust.params import SUPPORT_RING, support_level

UP = np.array([0.0, 0.0, 1.0])
TOP = 0.012  # a folded cloth, 12 mm thick, seen from above: its segment holds the top only


def _grid(x0, x1, y0, y1, z, step=0.004):
    x, y = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step))
    return np.c_[x.ravel(), y.ravel(), np.full(x.size, z)]


@pytest.fixture
def frame():
    rng = np.random.default_rng(3)
    cloth = _grid(-0.10, 0.10, -0.07, 0.07, TOP) + rng.normal(0, 0.0005, (1, 3)) * [0, 0, 1]
    floor = _grid(-0.30, 0.30, -0.20, 0.20, 0.0)
    floor = floor[(np.abs(floor[:, 0]) > 0.102) | (np.abs(floor[:, 1]) > 0.072)]  # hidden under the cloth
    neighbour = _grid(0.115, 0.20, -0.05, 0.05, 0.08)  # a tall box 1.5 cm away: above the cloth, not its support
    return cloth, np.concatenate([floor, neighbour])


def test_clean_segment_alone_gives_its_own_top(frame):
    cloth, _ = frame
    assert support_level(cloth, UP, None) == pytest.approx(TOP, abs=1e-3)


def test_the_floor_around_the_item_is_its_support(frame):
    cloth, obstacles = frame
    level = support_level(cloth, UP, None, obstacles)
    assert level == pytest.approx(0.0, abs=1e-3)
    assert support_level(cloth, UP, None, ObstacleIndex(obstacles, 0.02)) == pytest.approx(level, abs=1e-12)
    assert support_level(cloth, UP, 0.005, obstacles) == 0.005  # a known floor wins


def test_points_beyond_the_ring_or_above_the_item_do_not_count(frame):
    cloth, obstacles = frame
    far = obstacles[np.abs(obstacles[:, 0]) > 0.10 + SUPPORT_RING + 0.02]
    assert support_level(cloth, UP, None, far) == pytest.approx(TOP, abs=1e-3)
    high = obstacles[obstacles[:, 2] > 0.05]  # the neighbour only
    assert support_level(cloth, UP, None, high) == pytest.approx(TOP, abs=1e-3)
    assert support_level(cloth, UP, None, np.zeros((0, 3))) == pytest.approx(TOP, abs=1e-3)


def test_cna_pinch_on_a_clean_thin_segment_reaches_the_cloth_when_the_frame_is_given(frame):
    cloth, obstacles = frame
    rp = RobustParams()
    blind = plan_grasps(cloth, method="cna", gripper="pincher", rng=0)
    seen = plan_grasps(cloth, method="cna", gripper="pincher", rng=0, obstacles=obstacles)
    assert len(blind) and len(seen)
    # without the frame the support is the cloth's own top: the tips stop on it
    assert blind.poses[0][2, 3] >= TOP - 1e-3
    # with it, the tips go into the cloth and stay above the floor, margin both ways
    tip = seen.poses[0][2, 3]
    assert rp.floor_clearance < tip < TOP - 0.002
    assert seen.meta["p_success"][0] > blind.meta["p_success"][0]
