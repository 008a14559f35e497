"""Tests of graspkit.haf.grid: rolled height grids and their integral images."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from graspkit.errors import EmptyCloudError, InvalidParameterError
from graspkit.haf.grid import base_frame, height_grids, integral_images
from graspkit.haf.params import HAFGridParams, roll_angles


def test_default_rolls_are_13_steps_of_15_deg() -> None:
    rolls = np.rad2deg(roll_angles(HAFGridParams()))
    assert len(rolls) == 13
    np.testing.assert_allclose(rolls, np.arange(0, 181, 15))


def test_cell_keeps_highest_point_and_empty_cells_are_zero() -> None:
    # two points in one cell near the centre, one far cell; table frame (z = 0 is the table)
    pts = np.array([[0.003, 0.004, 0.05], [0.006, 0.002, 0.08], [0.105, 0.005, 0.02]])
    g = height_grids(pts, HAFGridParams(search_center=(0.0, 0.0, 0.0)))
    assert g.heights.shape == (13, 56, 56)
    assert g.base == 0.0
    # roll 0: rows along +x, cols along y0 = -y (right-handed with z = approach = -z)
    np.testing.assert_allclose(g.frame[:, 0], [1, 0, 0])
    np.testing.assert_allclose(g.frame[:, 1], [0, -1, 0])
    h0 = g.heights[0]
    assert h0[28, 27] == pytest.approx(0.08)
    assert h0[38, 27] == pytest.approx(0.02)
    assert np.count_nonzero(h0) == 2
    assert g.observed[0].sum() == 2
    assert (g.heights >= 0).all()


def test_roll_90_turns_rows_onto_y0() -> None:
    pts = np.array([[0.105, 0.0005, 0.03]])  # on +x: roll 90 closes along y0, so +x is along -jaw
    g = height_grids(pts, HAFGridParams(search_center=(0.0, 0.0, 0.0)))
    r90 = 6
    assert np.rad2deg(g.rolls[r90]) == pytest.approx(90)
    i, j = np.argwhere(g.heights[r90] > 0)[0]
    u, v = g.cell_offsets(np.array([i]), np.array([j]))
    xr, yr = g.axes(np.array([r90]))
    p = u[0] * xr[0] + v[0] * yr[0]
    assert np.linalg.norm(p[:2] - [0.105, 0.0]) < 0.01


def test_cell_points_round_trip_all_rolls() -> None:
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-0.15, 0.15, 200), rng.uniform(-0.15, 0.15, 200), rng.uniform(0.01, 0.2, 200)])
    g = height_grids(pts, HAFGridParams(search_center=(0.0, 0.0, 0.0)))
    r, i, j = np.nonzero(g.observed)
    back = g.cell_points(r, i, j, g.heights[r, i, j])
    np.testing.assert_allclose(back[:, 2], g.heights[r, i, j])
    # the points inside each occupied cell (in that roll's axes) have the cell's height as maximum
    xr, yr = g.axes(r)
    rel = pts[None, :, :] - back[:, None, :]
    du = np.einsum("mnk,mk->mn", rel, xr)
    dv = np.einsum("mnk,mk->mn", rel, yr)
    inside = (np.abs(du) <= 0.005 + 1e-12) & (np.abs(dv) <= 0.005 + 1e-12)
    assert inside.any(axis=1).all()
    top = np.where(inside, pts[None, :, 2], -np.inf).max(axis=1)
    np.testing.assert_allclose(top, g.heights[r, i, j])
    # and every point lands in some cell of every roll
    assert (g.observed.sum(axis=(1, 2)) > 0).all()


def test_heights_shift_positive_below_origin_plane() -> None:
    pts = np.array([[0.0, 0.0, -0.80], [0.02, 0.0, -0.75]])  # e.g. a camera-frame cloud
    g = height_grids(pts)
    assert g.base == pytest.approx(-0.80)
    assert g.heights.max() == pytest.approx(0.05)
    assert (g.heights >= 0).all()
    g2 = height_grids(pts, HAFGridParams(base_height=-0.9))
    assert g2.heights.max() == pytest.approx(0.15)


def test_other_approach_and_up() -> None:
    # a cloud whose "up" is +y: heights are measured along y
    pts = np.array([[0.0, 0.07, 0.0], [0.01, 0.02, 0.0]])
    g = height_grids(pts, up=(0, 1, 0))
    np.testing.assert_allclose(g.approach, [0, -1, 0])
    assert g.heights.max() == pytest.approx(0.07)
    # an explicit tilted approach is honoured
    g2 = height_grids(pts, HAFGridParams(approach=(0.0, -1.0, -1.0)))
    np.testing.assert_allclose(g2.approach, np.array([0, -1, -1]) / np.sqrt(2))
    np.testing.assert_allclose(np.linalg.det(g2.frame), 1.0)


def test_grid_shape_and_cell_size_configurable() -> None:
    pts = np.array([[0.0, 0.0, 0.1]])
    g = height_grids(pts, HAFGridParams(grid_shape=(32, 40), cell_size=0.005, roll_step_deg=45, roll_max_deg=180))
    assert g.heights.shape == (4, 32, 40)
    assert g.integral.shape == (4, 33, 41)


def test_errors_name_the_bad_value() -> None:
    with pytest.raises(EmptyCloudError, match="search centre"):
        height_grids(np.array([[5.0, 5.0, 0.1]]), HAFGridParams(search_center=(0.0, 0.0, 0.0)))
    with pytest.raises(InvalidParameterError, match="cell_size"):
        HAFGridParams(cell_size=0.5)
    with pytest.raises(InvalidParameterError, match="grid_shape"):
        HAFGridParams(grid_shape=(4, 4))
    with pytest.raises(InvalidParameterError, match="approach"):
        HAFGridParams(approach=(0.0, 0.0, 0.0))


def test_base_frame_is_right_handed() -> None:
    for a in ([0, 0, -1], [1, 0, 0], [0.3, -0.2, -0.9]):
        F = base_frame(np.array(a, float))
        np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
        assert np.linalg.det(F) == pytest.approx(1.0)
        np.testing.assert_allclose(F[:, 2], np.array(a) / np.linalg.norm(a))


@settings(max_examples=40, deadline=None)
@given(
    heights=arrays(np.float64, st.tuples(st.integers(1, 3), st.integers(1, 12), st.integers(1, 12)),
                   elements=st.floats(0, 1, allow_nan=False)),
    data=st.data(),
)
def test_integral_region_sums_equal_brute_force(heights: np.ndarray, data: st.DataObject) -> None:
    R, H, W = heights.shape
    AH = integral_images(heights)
    assert AH.shape == (R, H + 1, W + 1)
    r = data.draw(st.integers(0, R - 1))
    r0 = data.draw(st.integers(0, H - 1))
    r1 = data.draw(st.integers(r0 + 1, H))
    c0 = data.draw(st.integers(0, W - 1))
    c1 = data.draw(st.integers(c0 + 1, W))
    four = AH[r, r1, c1] - AH[r, r0, c1] - AH[r, r1, c0] + AH[r, r0, c0]
    assert four == pytest.approx(heights[r, r0:r1, c0:c1].sum(), abs=1e-9)


def test_grid_for_area_covers_the_rectangle_with_a_border():
    from graspkit.haf.params import HAFGridParams, grid_for_area

    kw = grid_for_area((0.0, 0.0, 0.0), (0.60, 0.39))
    assert kw["grid_shape"] == (76, 76) and kw["search_area"] == (0.60, 0.39)
    assert grid_for_area((0, 0, 0), (0.2, 0.5), cell_size=0.02)["grid_shape"] == (41, 41)
    HAFGridParams(**kw)  # valid HAF grid keywords
    with pytest.raises(InvalidParameterError, match="area"):
        grid_for_area((0, 0, 0), (0.0, 0.3))
