"""Tests of graspkit.training.haf: labelled windows, geometric labels, the training command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspkit.cli import main
from graspkit.grippers import PINCHER, WIDE_PARALLEL
from graspkit.haf import HAFModel, MODEL_FILES, load_model
from graspkit.haf.features import FeatureSet, default_features
from graspkit.haf.grid import height_grids
from graspkit.haf.params import HAFGridParams
from graspkit.haf.synthetic import box, height_field_cloud
from graspkit.training.haf import top1_precision, train_haf
from graspkit.training.haf_windows import collect_windows, geometric_labels, synthetic_episodes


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


def test_top1_precision() -> None:
    clouds = np.array([0, 0, 1, 1, 2])
    labels = np.array([True, False, False, True, False])
    scores = np.array([0.9, 0.1, 0.8, 0.2, -1.0])
    t = top1_precision(clouds, labels, scores)
    assert t["precision"] == pytest.approx(0.5) and t["clouds_predicted"] == 2


def test_train_command_regenerates_loadable_files(tmp_path, capsys) -> None:
    rc = main(["train", "haf", "--labels", "geometric", "--scenes", "10", "--pool", "2000", "--select", "40",
               "--max-windows", "600", "--neg-per-cloud", "100", "--kernels", "linear", "--seed", "5",
               "--out", str(tmp_path)])
    assert rc == 0
    assert "pincher" in capsys.readouterr().out
    fs = FeatureSet.load(tmp_path / "haf_features.npz")
    assert len(fs) == 40
    for name in ("pincher", "wide"):
        m = HAFModel.load(tmp_path / f"haf_svm_{name}.npz")
        side = json.loads((tmp_path / f"haf_svm_{name}.json").read_text())
        assert m.n_features == 40
        assert side["seed"] == 5 and side["labels"] == "geometric"
        assert {"accuracy", "precision", "recall"} <= set(side["validation"])
        assert side["counts"]["train_windows"] > 0 and side["counts"]["validation_windows"] > 0
        assert 0 <= side["test_detection"]["top1_success"] <= 1
    # same seed, same files
    rep = train_haf(tmp_path / "again", seed=5, n_scenes=10, labels="geometric", pool_size=2000, n_select=40,
                    max_windows=600, neg_per_cloud=100, classifier={"kernels": ("linear",)})
    np.testing.assert_array_equal(FeatureSet.load(tmp_path / "again" / "haf_features.npz").rects, fs.rects)
    assert rep["models"]["pincher"]["validation"] == json.loads((tmp_path / "haf_svm_pincher.json").read_text())["validation"]


def test_shipped_files() -> None:
    fs = default_features()
    assert 250 <= len(fs) <= 350
    assert set(np.unique(fs.n_regions)) <= {2, 3, 4}
    assert fs.meta["pool_size"] >= 70000
    for name in MODEL_FILES:
        m = load_model(name)
        assert m.n_features == len(fs)
        for key in ("validation", "test", "counts", "seed", "labels", "features", "data"):
            assert key in m.meta
