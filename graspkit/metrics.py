"""Scores of boolean predictions, shared by the learned planners' classifiers and their training."""

from __future__ import annotations

import numpy as np

__all__ = ["binary_scores"]


def binary_scores(y_true: np.ndarray, y_pred: np.ndarray) -> dict[str, float]:
    """Accuracy, precision, recall, F1 and balanced accuracy of boolean predictions.

    Parameters
    ----------
    y_true, y_pred : (M,) bool-like
        Labels and predictions.

    Returns
    -------
    dict
        ``accuracy``, ``precision``, ``recall``, ``f1``, ``balanced_accuracy`` (floats in [0, 1];
        a ratio with an empty denominator is 0), ``n`` and ``n_positive`` (ints).
    """
    t = np.asarray(y_true, dtype=bool)
    p = np.asarray(y_pred, dtype=bool)
    tp = float((t & p).sum())
    fp = float((~t & p).sum())
    fn = float((t & ~p).sum())
    tn = float((~t & ~p).sum())
    prec = tp / (tp + fp) if tp + fp else 0.0
    rec = tp / (tp + fn) if tp + fn else 0.0
    spec = tn / (tn + fp) if tn + fp else 0.0
    f1 = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
    return {"accuracy": (tp + tn) / max(len(t), 1), "precision": prec, "recall": rec, "f1": f1,
            "balanced_accuracy": 0.5 * (rec + spec), "n": int(len(t)), "n_positive": int(t.sum())}
