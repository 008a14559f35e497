"""Clutter mode's container (graspkit.strategy.clutter_tote): the floor and walls, given or found."""

from __future__ import annotations

import numpy as np
import pytest

import graspkit
from graspkit.errors import InvalidParameterError
from graspkit.strategy.clutter_params import ClutterParams
from graspkit.strategy.clutter_tote import find_support, tote_walls
from graspkit.transforms import matrix_from_axis_angle
from graspkit.workspace import Tote


def _tote_frame(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Floor, three walls of a 0.5 x 0.36 x 0.25 m tote and a 12 x 8 x 5 cm box; labels 0 and 1."""
    floor = np.c_[rng.uniform(-0.25, 0.25, 8000), rng.uniform(-0.18, 0.18, 8000), np.zeros(8000)]
    east = np.c_[np.full(2000, 0.25), rng.uniform(-0.18, 0.18, 2000), rng.uniform(0, 0.25, 2000)]
    west = np.c_[np.full(2000, -0.25), rng.uniform(-0.18, 0.18, 2000), rng.uniform(0, 0.25, 2000)]
    north = np.c_[rng.uniform(-0.25, 0.25, 2000), np.full(2000, 0.18), rng.uniform(0, 0.25, 2000)]
    g = np.arange(-0.06, 0.06, 0.003)
    gx, gy = np.meshgrid(g, g[np.abs(g) <= 0.04])
    top = np.c_[gx.ravel() + 0.05, gy.ravel(), np.full(gx.size, 0.05)]
    pts = np.concatenate([floor, east, west, north, top]) + rng.normal(scale=0.0007, size=(14000 + len(top), 3))
    return pts, np.r_[np.zeros(14000, int), np.ones(len(top), int)]


def _moved(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frame seen in another world frame: tilted 20 deg about x, turned 30 deg about z, moved."""
    R = matrix_from_axis_angle([0.0, 0.0, 1.0], np.radians(30)) @ matrix_from_axis_angle([1.0, 0.0, 0.0],
                                                                                      np.radians(20))
    t = np.array([0.8, -0.3, 0.4])
    return pts @ R.T + t, R, t


def test_found_container_in_a_moved_frame() -> None:
    pts, labels = _tote_frame(np.random.default_rng(0))
    moved, R, t = _moved(pts)
    up = R[:, 2]
    s = find_support(moved, up=up, rng=0)
    assert s.source == "planes"
    assert abs(s.normal @ up) > np.cos(np.radians(1))
    assert np.mean(s.foreground[labels == 1]) > 0.95 and np.mean(s.foreground[labels == 0]) < 0.01
    np.testing.assert_allclose(s.heights(moved[labels == 1]), 0.05, atol=0.004)
    # the walls: the floor, the three seen walls and the floor's footprint; every item point is inside
    assert s.walls is not None and len(s.walls.planes) >= 4
    inside = moved[labels == 1] @ s.walls.planes[:, :3].T + s.walls.planes[:, 3]
    assert (inside > 0).all()


def test_given_workspace_is_used_and_checked() -> None:
    pts, labels = _tote_frame(np.random.default_rng(1))
    moved, R, t = _moved(pts)
    tote = Tote(inner_size=(0.5, 0.36, 0.25), origin=tuple(t), east=tuple(R[:, 0]))
    s = find_support(moved, up=R[:, 2], workspace=tote, rng=0)
    assert s.source == "workspace"
    assert np.mean(s.foreground[labels == 1]) > 0.95 and not s.foreground[labels == 0].any()
    walls = tote_walls(tote, R[:, 2])
    assert len(walls.planes) == 5 and np.isinf(walls.top[0])
    with pytest.raises(InvalidParameterError, match="workspace"):
        find_support(moved, workspace=(0.5, 0.36, 0.25))
    with pytest.raises(InvalidParameterError, match="background"):
        ClutterParams(background="walls")


def test_never_plans_on_the_floor_or_walls() -> None:
    pts, labels = _tote_frame(np.random.default_rng(2))
    moved, R, _ = _moved(pts)
    empty = graspkit.plan_grasps(moved[labels == 0], method="clutter", up=R[:, 2], rng=0)
    assert len(empty) == 0 and "item" in empty.reason
    grasps = graspkit.plan_grasps(moved, method="clutter", gripper=("vacuum", "wide"), up=R[:, 2], rng=0,
                                  planners=("cna", "topdown"))
    assert len(grasps) and grasps.info["support"] == "planes"
    # every grasp is on the box: its tool point within 1.5 cm of a box point
    d = np.linalg.norm(grasps.positions[:, None] - moved[labels == 1][None], axis=2).min(axis=1)
    assert (d < 0.015).all()
