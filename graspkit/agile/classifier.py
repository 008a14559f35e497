"""The AGILE hand classifier: a linear SVM on HOG descriptors.

:class:`AgileClassifier` is a scikit-learn style estimator (parameters in ``__init__``, learning
in :meth:`AgileClassifier.fit`, learned attributes ending in ``_``) that standardises the
descriptors and fits ``sklearn.svm.LinearSVC``.  For inference it turns into an
:class:`AgileModel`: plain arrays ``mean``, ``scale``, ``w`` and ``b`` with
``value = ((x - mean) / scale) . w + b``, saved as ``.npz`` with a ``.json`` sidecar and loaded
without pickle or scikit-learn.

References
----------
Thesis section 3.1.2 (hands classified by machine learning on automatically labelled data);
ten Pas and Platt, ISRR 2015 (linear SVM on HOG features).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, ModelFileError
from ..metrics import binary_scores  # re-exported: part of this module's public names
from .params import DescriptorParams

__all__ = ["AgileClassifier", "AgileModel", "binary_scores"]


@dataclass
class AgileModel:
    """A trained linear SVM as plain arrays.

    Attributes
    ----------
    mean, scale : (F,) float
        Standardisation of the descriptors.
    w : (F,) float
        Weights of the standardised descriptor.
    b : float
        Bias.
    descriptor : DescriptorParams
        The descriptor the model was trained on.
    info : dict
        The sidecar (training data, counts, validation scores, seed).
    """

    mean: np.ndarray
    scale: np.ndarray
    w: np.ndarray
    b: float
    descriptor: DescriptorParams = field(default_factory=DescriptorParams)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_features(self) -> int:
        return len(self.w)

    def decision_function(self, x: np.ndarray) -> np.ndarray:
        """SVM values (M,) of descriptors ``x`` (M, F); positive = predicted grasp."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.n_features:
            raise InvalidParameterError(f"descriptors must be (M, {self.n_features}), got {x.shape}")
        return ((x - self.mean) / self.scale) @ self.w + self.b

    def save(self, path: str | Path, sidecar: bool = True) -> Path:
        """Write ``path`` (.npz) and, with ``sidecar``, ``path`` with suffix .json."""
        from ..cloud.io import atomic_write_bytes
        import io

        path = Path(path)
        d = self.descriptor
        buf = io.BytesIO()
        np.savez_compressed(buf, mean=self.mean, scale=self.scale, w=self.w, b=np.float64(self.b),
                            descriptor=np.array([d.image_size, d.cell_size, d.block_size, d.orientations]))
        atomic_write_bytes(path, buf.getvalue())
        if sidecar:
            atomic_write_bytes(path.with_suffix(".json"),
                               (json.dumps(self.info, indent=2, sort_keys=True, default=_jsonable) + "\n").encode())
        return path

    @classmethod
    def load(cls, path: str | Path) -> "AgileModel":
        """Read a model written by :meth:`save` (and its sidecar, if present)."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                mean, scale, w, b, desc = (z["mean"], z["scale"], z["w"], float(z["b"]), z["descriptor"])
        except (OSError, KeyError, ValueError) as exc:
            raise ModelFileError(f"cannot read the AGILE model {path}: {exc}") from None
        if not (mean.shape == scale.shape == w.shape) or mean.ndim != 1:
            raise ModelFileError(f"the AGILE model {path} has inconsistent array shapes")
        info: dict[str, Any] = {}
        side = path.with_suffix(".json")
        if side.is_file():
            info = json.loads(side.read_text())
        d = DescriptorParams(*(int(v) for v in desc))
        return cls(mean.astype(np.float64), scale.astype(np.float64), w.astype(np.float64), b, d, info)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


class AgileClassifier:
    """Standardisation + ``LinearSVC``, scikit-learn style.

    Parameters
    ----------
    C : float
        SVM regularisation (> 0).
    class_weight : "balanced" or None
    max_iter : int
        Solver iterations.
    random_state : int
        Seed of the solver.
    """

    def __init__(self, C: float = 0.1, class_weight: str | None = "balanced", max_iter: int = 2000,
                 random_state: int = 0) -> None:
        self.C = C
        self.class_weight = class_weight
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, x: np.ndarray, y: np.ndarray) -> "AgileClassifier":
        """Learn ``mean_``, ``scale_``, ``coef_``, ``intercept_`` from descriptors and labels."""
        from sklearn.svm import LinearSVC

        if not self.C > 0:
            raise InvalidParameterError(f"C must be > 0, got {self.C!r}")
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=bool)
        if len(np.unique(y)) < 2:
            raise InvalidParameterError("training needs both positive and negative hands")
        self.mean_ = x.mean(0)
        sd = x.std(0)
        self.scale_ = np.where(sd > 1e-3, sd, 1.0)  # near-constant HOG bins are not blown up
        svc = LinearSVC(C=self.C, class_weight=self.class_weight, max_iter=self.max_iter, tol=1e-3,
                        random_state=self.random_state, dual=False)
        svc.fit((x - self.mean_) / self.scale_, y)
        self.coef_ = svc.coef_[0].astype(np.float64)
        self.intercept_ = float(svc.intercept_[0])
        return self

    def decision_function(self, x: np.ndarray) -> np.ndarray:
        return ((np.asarray(x, dtype=np.float64) - self.mean_) / self.scale_) @ self.coef_ + self.intercept_

    def predict(self, x: np.ndarray) -> np.ndarray:
        return self.decision_function(x) > 0

    def to_model(self, descriptor: DescriptorParams | None = None, info: dict[str, Any] | None = None) -> AgileModel:
        """The fitted classifier as plain arrays."""
        return AgileModel(self.mean_.copy(), self.scale_.copy(), self.coef_.copy(), self.intercept_,
                          descriptor or DescriptorParams(), dict(info or {}))
