"""Tests of graspkit.training.haf: top-1 precision, the training command, the shipped files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspkit.cli import main
from graspkit.haf import HAFModel, MODEL_FILES, load_model
from graspkit.haf.features import FeatureSet, default_features
from graspkit.training.haf import top1_precision, train_haf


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
