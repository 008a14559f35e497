"""Scores of boolean predictions."""

import pytest

from graspkit.agile.classifier import binary_scores as agile_scores
from graspkit.haf.classifier import binary_scores as haf_scores
from graspkit.metrics import binary_scores


def test_binary_scores_counts():
    s = binary_scores([1, 1, 0, 0, 1], [1, 0, 0, 1, 1])  # tp 2, fn 1, fp 1, tn 1
    assert s["n"] == 5 and s["n_positive"] == 3
    assert s["accuracy"] == pytest.approx(3 / 5)
    assert s["precision"] == pytest.approx(2 / 3) and s["recall"] == pytest.approx(2 / 3)
    assert s["f1"] == pytest.approx(2 / 3)
    assert s["balanced_accuracy"] == pytest.approx(0.5 * (2 / 3 + 1 / 2))


def test_binary_scores_empty_denominators_are_zero():
    s = binary_scores([0, 0], [0, 0])
    assert s["precision"] == 0.0 and s["recall"] == 0.0 and s["f1"] == 0.0 and s["accuracy"] == 1.0
    assert binary_scores([], [])["accuracy"] == 0.0


def test_planners_share_the_one_implementation():
    assert agile_scores is binary_scores and haf_scores is binary_scores
