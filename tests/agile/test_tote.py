"""AGILE in a tote: top-down frames, obstacles in the hand search, the swept-tool drop, the pinch fallback,
sample spreading and hand deduplication."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.agile import plan_agile, run_agile
from graspkit.agile.candidates import generate_hands
from graspkit.agile.detect import _distinct, spread_candidates
from graspkit.agile.topdown import top_frames, top_samples
from graspkit.collision import swept_collisions
from graspkit.errors import InvalidParameterError
from graspkit.grippers import PINCHER

UP = np.array([0.0, 0.0, 1.0])


def _grid(x: tuple[float, float], y: tuple[float, float], z: float, step: float = 0.003) -> np.ndarray:
    gx, gy = np.meshgrid(np.arange(x[0], x[1] + 1e-9, step), np.arange(y[0], y[1] + 1e-9, step), indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])


def _bar(width: float = 0.02, length: float = 0.10, height: float = 0.04) -> np.ndarray:
    """The top and the two long sides of a bar lying along y on the floor z = 0 (seen from above)."""
    top = _grid((-width / 2, width / 2), (-length / 2, length / 2), height)
    zs = np.arange(0.003, height, 0.003)
    ys = np.arange(-length / 2, length / 2 + 1e-9, 0.003)
    gy, gz = np.meshgrid(ys, zs, indexing="ij")
    sides = [np.column_stack([np.full(gy.size, s * width / 2), gy.ravel(), gz.ravel()]) for s in (-1, 1)]
    return np.concatenate([top, *sides])


def _tote(half: float = 0.12, wall: float = 0.15) -> np.ndarray:
    """Floor (z = 0) and four walls of a tote around the origin, as observed points."""
    floor = _grid((-half, half), (-half, half), 0.0, 0.005)
    zs = np.arange(0.0, wall + 1e-9, 0.005)
    s = np.arange(-half, half + 1e-9, 0.005)
    a, z = np.meshgrid(s, zs, indexing="ij")
    a, z = a.ravel(), z.ravel()
    walls = [np.column_stack([np.full(a.size, v * half), a, z]) for v in (-1, 1)]
    walls += [np.column_stack([a, np.full(a.size, v * half), z]) for v in (-1, 1)]
    return np.concatenate([floor, *walls])


def test_top_frames_close_across_the_minor_extent_and_skip_wide_material() -> None:
    bar = _bar()
    idx = top_samples(bar, UP, 0.01)
    heights = bar[idx, 2]
    assert np.allclose(heights, 0.04)  # the highest point of each column
    frames = top_frames(bar[idx], bar, UP, radius=0.035, num_yaws=4, max_width=PINCHER.max_opening, band=0.01)
    assert len(frames) == 4 * len(idx)
    assert np.allclose(frames.normals, UP)
    np.testing.assert_allclose(np.cross(frames.normals, frames.axes), frames.binormals, atol=1e-12)
    first = frames.binormals[::4][frames.valid[::4]]
    assert len(first) and np.all(np.abs(first[:, 0]) > 0.9)  # the first yaw closes across the 2 cm side
    floor = _grid((-0.1, 0.1), (-0.1, 0.1), 0.0)
    wide = top_frames(np.array([[0.0, 0.0, 0.0]]), floor, UP, radius=0.035, num_yaws=2,
                      max_width=PINCHER.max_opening, band=0.01)
    assert not wide.valid.any()  # a floor is wider than the opening everywhere


def test_obstacles_stop_the_hand_above_the_floor() -> None:
    bar = _bar(height=0.03)
    idx = top_samples(bar, UP, 0.01)
    frames = top_frames(bar[idx], bar, UP, radius=0.035, num_yaws=1, max_width=PINCHER.max_opening, band=0.01)
    frames = frames.take(np.flatnonzero(frames.valid))
    free = generate_hands(bar, frames, PINCHER, orientations=np.array([0.0]))
    floor = _grid((-0.1, 0.1), (-0.1, 0.1), 0.0)
    blocked = generate_hands(bar, frames, PINCHER, orientations=np.array([0.0]), obstacles=floor)
    assert len(free) and len(blocked)
    tips_free = free.positions[:, 2]
    tips_blocked = blocked.positions[:, 2]
    assert tips_free.min() < 0.0  # without the floor the fingertips go below it
    assert tips_blocked.min() > 0.0  # with it they stop above


def test_agile_in_a_tote_returns_only_hands_that_clear() -> None:
    bar = _bar(width=0.02, height=0.04)
    tote = _tote()
    g = plan_agile(bar, gripper=PINCHER, rng=0, obstacles=tote, num_samples=400)
    assert len(g) > 0
    hits = swept_collisions(g.poses, PINCHER, tote, widths=np.minimum(g.widths, PINCHER.max_opening))
    assert not hits.hit.any()
    assert g.approaches[0] @ -UP > np.cos(np.radians(30))  # the best comes from above
    assert sum(g.info["dropped"].values()) > 0  # the side hands that would enter the walls were dropped
    surface = plan_agile(bar, gripper=PINCHER, rng=0, obstacles=tote, num_samples=400, approach_sampling="surface",
                         pinch_fallback=False)
    assert len(surface) < len(g)


def test_pinch_fallback_on_a_flat_wide_item() -> None:
    cloth = _grid((-0.06, 0.06), (-0.05, 0.05), 0.012)  # 12 x 10 cm, 1.2 cm thick: no gap for a finger
    floor = _grid((-0.12, 0.12), (-0.12, 0.12), 0.0, 0.005)
    g = plan_agile(cloth, gripper=PINCHER, rng=0, obstacles=floor)
    assert len(g) > 0 and g.info["fallback"] == "pinch"
    assert np.allclose(g.approaches, -UP)
    assert np.all((g.positions[:, 2] > 0.0) & (g.positions[:, 2] <= 0.012 + 1e-9))  # tips in the material
    assert np.all(g.meta["pinch_depth"] >= 0)
    none = plan_agile(cloth, gripper=PINCHER, rng=0, obstacles=floor, pinch_fallback=False)
    assert len(none) == 0 and none.reason


def test_spread_candidates_keeps_one_per_cube() -> None:
    pts = np.random.default_rng(0).uniform(0, 0.05, (5000, 3))
    keep = spread_candidates(pts, np.arange(len(pts)), 0.01, np.random.default_rng(1))
    cells = np.floor(pts[keep] / 0.01).astype(np.int64)
    assert len(np.unique(cells, axis=0)) == len(keep) == 125
    assert np.all(np.diff(keep) > 0)


def test_dedupe_keeps_the_first_of_identical_hands(handle_cylinder) -> None:
    res = run_agile(handle_cylinder[0], rng=0, num_samples=300, dedupe_distance=None, rank="nominal")
    poses = res.grasps.poses
    doubled = np.concatenate([poses, poses])
    first = _distinct(doubled, 0.005)
    assert len(first) <= len(poses) and np.all(first < len(poses))
    assert len(_distinct(poses, 0.005)) == len(first)
    fewer = run_agile(handle_cylinder[0], rng=0, num_samples=300, rank="nominal")
    assert len(fewer.grasps) <= len(res.grasps)


@pytest.mark.parametrize("kw", [{"approach_sampling": "side"}, {"top_tilt_deg": 95.0}, {"pinch_below": 2.0},
                                {"top_yaws": 0}, {"sample_spacing": -0.01}, {"dedupe_distance": 0.0}])
def test_bad_tote_parameters_raise(kw) -> None:
    with pytest.raises(InvalidParameterError):
        plan_agile(_bar(), gripper=PINCHER, rng=0, **kw)
