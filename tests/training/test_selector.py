"""Selector training on a tiny simulated data set, and the pick / train CLI."""

from __future__ import annotations

import json

import numpy as np

from graspkit.cli import main
from graspkit.strategy.selector import LearnedSelector
from graspkit.training.selector import SelectorData, collect_selector_data, evaluate_selector, train_selector


def test_collect_is_deterministic_and_labels_make_sense() -> None:
    a = collect_selector_data(["composition_book", "white_facecloth"], 3, seed=0)
    b = collect_selector_data(["composition_book", "white_facecloth"], 3, seed=0)
    np.testing.assert_array_equal(a.Y, b.Y)
    np.testing.assert_allclose(a.X, b.X)
    assert a.X.shape == (6, 13) and a.Y.shape == (6, 4)
    book, cloth = a.items == "composition_book", a.items == "white_facecloth"
    # a book (flat in most resting poses) lifts with the cup; a face cloth never seals (deformable)
    assert a.Y[book, 0].sum() >= 2 and not a.Y[cloth, 0].any()


def test_evaluate_selector_counts_policies() -> None:
    rng = np.random.default_rng(0)
    items = np.array(["composition_book"] * 4 + ["white_facecloth"] * 4 + ["duct_tape"] * 4)
    X = rng.normal(size=(12, 13))
    X[4:8, 4] += 5  # facecloths look different
    Y = np.zeros((12, 4), bool)
    Y[:4, 0] = True
    Y[4:8, 2] = True
    Y[8:, 0] = True
    data = SelectorData(X, Y, items, __import__("graspkit.strategy.selector", fromlist=["x"]).SELECTOR_STRATEGIES)
    ev = evaluate_selector(data, folds=3, seed=0)
    # Table 4.7: book -> cna+vacuum (works), facecloth -> cna+pincher (works), duct tape -> HAF first (fails here)
    assert abs(ev["table_4_7_first_choice"] - 8 / 12) < 1e-9
    assert abs(ev["always_cna_vacuum"] - 8 / 12) < 1e-9
    assert ev["oracle_any_strategy"] == 1.0


def test_train_writes_model_and_sidecar_then_pick_uses_it(tmp_path, capsys) -> None:
    out = tmp_path / "sel.npz"
    side = train_selector(out, seed=0, attempts=1, items=["composition_book", "white_facecloth", "crayons"], folds=3)
    assert out.is_file() and out.with_suffix(".json").is_file()
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["segments"] == side["segments"] >= 2
    sel = LearnedSelector.load(out)
    assert len(sel.rank(np.random.default_rng(0).uniform(-0.05, 0.05, (500, 3)))) == 4
    assert main(["pick", str(__import__("graspkit.cli", fromlist=["x"]).demo_cloud_path()), "--item", "crayons"]) == 0
    assert "cna+vacuum" in capsys.readouterr().out
