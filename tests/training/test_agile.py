"""AGILE training data: the cameras around the target and the rendered clouds."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.training.agile import look_at, training_clouds


def test_look_at_points_the_optical_axis_at_the_target_with_image_y_down():
    pos, target = np.array([0.4, -0.3, 0.5]), np.array([0.0, 0.1, 0.05])
    T = look_at(pos, target)
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(T[:3, 3], pos)
    np.testing.assert_allclose(R[:, 2], (target - pos) / np.linalg.norm(target - pos), atol=1e-12)
    assert R[2, 0] == pytest.approx(0.0, abs=1e-12)  # image x is level
    assert R[2, 1] < 0  # image y points down in the world


def test_training_clouds_are_reproducible_views_of_a_target_on_the_floor():
    items = ["crayons", "expo_eraser", "composition_book"]
    got = list(training_clouds(items, 2, rng=0, n_views=2))
    assert len(got) == 2 and all(name in items for _, name in got)
    for cloud, _ in got:
        pts = np.asarray(cloud.points if hasattr(cloud, "points") else cloud)
        assert len(pts) >= 100 and np.isfinite(pts).all()
        assert pts[:, 2].min() > -0.01  # on or above the floor
    again = list(training_clouds(items, 2, rng=0, n_views=2))
    np.testing.assert_array_equal(np.asarray(got[0][0].points), np.asarray(again[0][0].points))
