"""Clutter clearance (graspkit.strategy.clutter_clearance): the tool's swept volume."""

import numpy as np

from graspkit.grippers import VACUUM
from graspkit.strategy.clutter_clearance import clearance_mask
from graspkit.strategy.clutter_params import ClutterParams


def _down(x, y, z):
    pose = np.diag([1.0, -1.0, -1.0, 1.0])
    pose[:3, 3] = (x, y, z)
    return pose


def test_walls_block_only_when_the_background_is_the_tote():
    near_wall = _down(0.29, 0.0, 0.05)  # the cup's rim is past the east wall's inner face
    mid = _down(0.0, 0.0, 0.05)
    empty = np.zeros((0, 3))
    assert clearance_mask(np.stack([mid, near_wall]), VACUUM, empty).tolist() == [True, False]
    assert clearance_mask(near_wall[None], VACUUM, empty, params=ClutterParams(background="none")).tolist() == [True]
    assert clearance_mask(np.zeros((0, 4, 4)), VACUUM, empty).shape == (0,)
