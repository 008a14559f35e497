"""Labelled HAF windows: geometric labels with known answers, collected windows per gripper."""

from __future__ import annotations

import numpy as np

from graspkit.grippers import PINCHER, WIDE_PARALLEL
from graspkit.haf.grid import height_grids
from graspkit.haf.params import HAFGridParams
from graspkit.haf.synthetic import box, height_field_cloud
from graspkit.training.haf_windows import balance, collect_windows, geometric_labels, synthetic_episodes


def _labels_at(pts: np.ndarray, gripper, roll_deg: float, xy=(0.0, 0.0)) -> bool:
    g = height_grids(pts, HAFGridParams(search_center=(0.0, 0.0, 0.0)))
    r = int(round(roll_deg / 15))
    # the cell of roll r whose centre is nearest to xy
    R, H, W = g.shape
    ii, jj = np.meshgrid(np.arange(7, H - 7), np.arange(7, W - 7), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    xy_c = g.cell_points(np.full(len(ii), r), ii, jj, np.zeros(len(ii)))[:, :2]
    k = np.argmin(np.linalg.norm(xy_c - xy, axis=1))
    return bool(geometric_labels(g, np.array([r]), ii[k:k + 1], jj[k:k + 1], gripper)[0])


def test_geometric_labels_known_answers() -> None:
    bar = height_field_cloud([box((0.0, 0.0), (0.15, 0.02, 0.04))], table=False, rng=0)
    assert _labels_at(bar, PINCHER, 90)      # roll 90 closes along y0 = -y: across the bar
    assert not _labels_at(bar, PINCHER, 0)   # along the bar
    big = height_field_cloud([box((0.0, 0.0), (0.10, 0.10, 0.06))], table=False, rng=0)
    assert not _labels_at(big, PINCHER, 0)
    assert not _labels_at(big, PINCHER, 90)
    mid = height_field_cloud([box((0.0, 0.0), (0.15, 0.06, 0.05))], table=False, rng=0)
    assert _labels_at(mid, WIDE_PARALLEL, 90)
    assert not _labels_at(mid, PINCHER, 90)


def test_collected_windows_are_labelled_grouped_and_split() -> None:
    sets, tests = collect_windows(synthetic_episodes(10, rng=0), ["pincher", "wide"], neg_per_cloud=50, rng=0)
    for name in ("pincher", "wide"):
        ws = sets[name]
        assert ws.lattices.shape == (len(ws), 225)
        assert ws.labels.dtype == bool
        assert set(np.unique(ws.groups)) <= set(range(10))
        assert ws.info["positives_all"] >= ws.labels.sum()
    # the same windows for both grippers, more positives for the wider one
    np.testing.assert_array_equal(sets["pincher"].lattices, sets["wide"].lattices)
    assert sets["wide"].labels.sum() > sets["pincher"].labels.sum()
    assert [ep.group for ep in tests] == [4, 9]
    again, _ = collect_windows(synthetic_episodes(10, rng=0), ["pincher", "wide"], neg_per_cloud=50, rng=0)
    np.testing.assert_array_equal(sets["pincher"].labels, again["pincher"].labels)


def test_balance_keeps_the_positive_share_and_the_cap() -> None:
    sets, _ = collect_windows(synthetic_episodes(6, rng=1), ["wide"], neg_per_cloud=80, rng=1)
    ws = sets["wide"]
    out = balance(ws, 60, pos_fraction=0.5, rng=0)
    assert len(out) <= 60 and out.lattices.shape[1] == ws.lattices.shape[1]
    n_pos = int(out.labels.sum())
    assert n_pos == min(int(ws.labels.sum()), 30)
    again = balance(ws, 60, pos_fraction=0.5, rng=0)
    np.testing.assert_array_equal(out.labels, again.labels)
