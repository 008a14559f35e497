"""Clutter segmentation (graspkit.strategy.clutter_segment): background removal and surfaces."""

import numpy as np

from graspkit.strategy.clutter_params import ClutterParams
from graspkit.strategy.clutter_segment import extract_surfaces, heights, remove_background


def _floor_and_box(rng):
    floor = np.column_stack([rng.uniform(-0.28, 0.28, (3000, 2)), np.zeros(3000)])
    wall = np.column_stack([np.full(500, 0.30), rng.uniform(-0.19, 0.19, 500), rng.uniform(0, 0.3, 500)])
    g = np.arange(-0.04, 0.04, 0.003)
    xx, yy = np.meshgrid(g, g)
    top = np.column_stack([xx.ravel(), yy.ravel(), np.full(xx.size, 0.08)])
    return np.vstack([floor, wall, top, [[np.nan, 0, 0]]]), len(floor) + len(wall)


def test_known_tote_background_keeps_only_the_item():
    pts, n_bg = _floor_and_box(np.random.default_rng(0))
    keep = remove_background(pts, params=ClutterParams(background="tote"))
    assert not keep[:n_bg].any() and keep[n_bg:-1].all() and not keep[-1]
    np.testing.assert_allclose(heights(pts[n_bg:n_bg + 3], np.array([0, 0, 1.0]), ClutterParams()), 0.08)


def test_surfaces_are_ranked_highest_first_and_cover_the_item():
    pts, n_bg = _floor_and_box(np.random.default_rng(1))
    surfaces = extract_surfaces(pts, params=ClutterParams(background="tote"), rng=0)
    assert surfaces and all(a.top >= b.top for a, b in zip(surfaces, surfaces[1:]))
    assert surfaces[0].kind == "plane" and surfaces[0].top == np.float64(0.08)
    assert set(surfaces[0].indices) <= set(range(n_bg, len(pts) - 1))
