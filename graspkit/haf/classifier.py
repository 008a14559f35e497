"""The HAF window classifier: a scikit-learn style estimator for training, plain arrays at run time.

Training (:class:`HAFClassifier`) standardises the HAF vectors and fits an SVM, choosing the
kernel (linear or RBF) and its ``C``/``gamma`` on a held-out validation split.  Inference
(:class:`HAFModel`) needs only NumPy: the fitted model is exported to an ``.npz`` of plain arrays
(scaler mean and scale, support vectors, dual coefficients, intercept, gamma; for a linear kernel
also the collapsed weight vector) and its decision function is recomputed from them.  No pickle,
no scikit-learn import at run time.

References
----------
Thesis section 3.1.1 (HAF vectors classified by an SVM); Fischinger et al., IJRR 2015.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError, MissingDependencyError, ModelFileError
from ..metrics import binary_scores  # re-exported: part of this module's public names

__all__ = ["HAFClassifier", "HAFModel", "binary_scores"]

_FORMAT = "graspkit-haf-svm-1"


class HAFClassifier:
    """Feature scaling + SVM, kernel and hyper-parameters chosen on a validation split.

    Parameters
    ----------
    kernels : sequence of {"linear", "rbf"}
        Kernels tried.
    C_values : sequence of float
        Soft-margin penalties tried for every kernel.
    gamma_factors : sequence of float
        RBF widths tried, as multiples of ``1 / n_features`` (standardised inputs).
    validation_fraction : float
        Share of the training data held out to choose the configuration.
    metric : str
        Key of :func:`binary_scores` maximised on the validation split.
    class_weight : {"balanced", None}
        Passed to the SVM.
    max_support_vectors : int
        RBF configurations with more support vectors are skipped (run-time cost and model size).
    random_state : int
        Seed of the validation split.

    Attributes
    ----------
    scaler_ : sklearn StandardScaler
    svm_ : sklearn SVC
    config_ : dict
        The chosen kernel, ``C`` and ``gamma``.
    validation_ : list of dict
        Scores of every configuration tried on the validation split.
    """

    def __init__(
        self,
        kernels: Sequence[str] = ("linear", "rbf"),
        C_values: Sequence[float] = (0.1, 1.0, 10.0),
        gamma_factors: Sequence[float] = (0.5, 1.0, 2.0),
        validation_fraction: float = 0.25,
        metric: str = "f1",
        class_weight: str | None = "balanced",
        max_support_vectors: int = 800,
        random_state: int = 0,
    ) -> None:
        self.kernels = kernels
        self.C_values = C_values
        self.gamma_factors = gamma_factors
        self.validation_fraction = validation_fraction
        self.metric = metric
        self.class_weight = class_weight
        self.max_support_vectors = max_support_vectors
        self.random_state = random_state

    def _configs(self, n_features: int) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        for k in self.kernels:
            if k not in ("linear", "rbf"):
                raise InvalidParameterError(f"kernel must be 'linear' or 'rbf', got {k!r}")
            for C in self.C_values:
                if k == "linear":
                    out.append({"kernel": "linear", "C": float(C)})
                else:
                    for gf in self.gamma_factors:
                        out.append({"kernel": "rbf", "C": float(C), "gamma": float(gf) / n_features})
        return out

    @staticmethod
    def _svc(cfg: dict[str, Any], class_weight: str | None) -> Any:
        from sklearn.svm import SVC

        kw = {"gamma": cfg["gamma"]} if cfg["kernel"] == "rbf" else {}
        return SVC(kernel=cfg["kernel"], C=cfg["C"], class_weight=class_weight, cache_size=500, **kw)

    def fit(self, X: np.ndarray, y: np.ndarray, validation_mask: np.ndarray | None = None) -> "HAFClassifier":
        """Choose the configuration on a validation split, then refit it on all of ``X``.

        ``validation_mask`` (M,) bool marks the validation rows (e.g. whole held-out scenes, so
        that neighbouring windows of one scene do not sit on both sides); by default a random
        ``validation_fraction`` of the rows.
        """
        try:
            from sklearn.preprocessing import StandardScaler
        except ImportError as exc:  # pragma: no cover
            raise MissingDependencyError("training HAF needs scikit-learn") from exc
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=bool)
        if X.ndim != 2 or len(X) != len(y):
            raise InvalidParameterError(f"X must be (M, F) with M = len(y), got {X.shape} and {y.shape}")
        if y.sum() < 4 or (~y).sum() < 4:
            raise InvalidParameterError(f"need at least 4 positive and 4 negative windows, got {int(y.sum())}/{int((~y).sum())}")
        if validation_mask is None:
            rng = np.random.default_rng(self.random_state)
            perm = rng.permutation(len(y))
            n_val = int(round(self.validation_fraction * len(y)))
            val, tr = perm[:n_val], perm[n_val:]
        else:
            vm = np.asarray(validation_mask, dtype=bool)
            if vm.shape != y.shape or vm.all() or not vm.any():
                raise InvalidParameterError("validation_mask must be (M,) bool with both True and False rows")
            val, tr = np.flatnonzero(vm), np.flatnonzero(~vm)
        scaler = StandardScaler().fit(X[tr])
        Xt, Xv = scaler.transform(X[tr]), scaler.transform(X[val])
        results = []
        for cfg in self._configs(X.shape[1]):
            svm = self._svc(cfg, self.class_weight).fit(Xt, y[tr])
            n_sv = int(svm.support_vectors_.shape[0])
            sc = binary_scores(y[val], svm.decision_function(Xv) > 0)
            results.append({**cfg, "n_support": n_sv, **sc,
                            "eligible": cfg["kernel"] == "linear" or n_sv <= self.max_support_vectors})
        eligible = [r for r in results if r["eligible"]] or results
        best = max(eligible, key=lambda r: (r[self.metric], r["kernel"] == "linear"))
        self.config_ = {k: best[k] for k in ("kernel", "C", "gamma") if k in best}
        self.validation_ = results
        self.validation_score_ = {k: best[k] for k in ("accuracy", "precision", "recall", "f1",
                                                       "balanced_accuracy", "n", "n_positive")}
        self.scaler_ = StandardScaler().fit(X)
        self.svm_ = self._svc(self.config_, self.class_weight).fit(self.scaler_.transform(X), y)
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """Signed distance to the boundary; > 0 means a good grasp window."""
        return self.svm_.decision_function(self.scaler_.transform(np.asarray(X, dtype=np.float64)))

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Boolean labels."""
        return self.decision_function(X) > 0

    def export(self, **meta: Any) -> "HAFModel":
        """The fitted model as plain arrays (:class:`HAFModel`)."""
        svm = self.svm_
        sign = 1.0 if bool(svm.classes_[1]) else -1.0  # sklearn: positive score = classes_[1]
        dual = sign * np.asarray(svm.dual_coef_[0], dtype=np.float64)
        sv = np.asarray(svm.support_vectors_, dtype=np.float64)
        b = sign * float(svm.intercept_[0])
        kernel = self.config_["kernel"]
        arrays = {
            "mean": np.asarray(self.scaler_.mean_, dtype=np.float64),
            "scale": np.asarray(self.scaler_.scale_, dtype=np.float64),
            "intercept": np.array(b),
            "gamma": np.array(self.config_.get("gamma", 0.0)),
        }
        if kernel == "linear":
            arrays["coef"] = dual @ sv
            arrays["support_vectors"] = np.zeros((0, sv.shape[1]))
            arrays["dual_coef"] = np.zeros(0)
        else:
            arrays["support_vectors"] = sv
            arrays["dual_coef"] = dual
        return HAFModel(kernel=kernel, meta={"config": self.config_, **meta}, **arrays)


@dataclass(eq=False)
class HAFModel:
    """A trained HAF SVM as plain arrays; ``decision_function`` runs in NumPy only.

    Attributes
    ----------
    kernel : {"linear", "rbf"}
    mean, scale : (F,) float
        Standardisation ``z = (x - mean) / scale``.
    support_vectors : (S, F) float
        In standardised units (RBF).
    dual_coef : (S,) float
        ``y_i alpha_i`` with the sign convention "positive = good grasp".
    intercept : float
    gamma : float
        RBF width, ``K = exp(-gamma |z - s|^2)``.
    coef : (F,) float or None
        Linear kernel: ``f(z) = coef . z + intercept``.
    meta : dict
        Training provenance (sidecar contents).
    """

    kernel: str
    mean: np.ndarray
    scale: np.ndarray
    support_vectors: np.ndarray
    dual_coef: np.ndarray
    intercept: np.ndarray | float
    gamma: np.ndarray | float
    coef: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kernel not in ("linear", "rbf"):
            raise ModelFileError(f"HAF model kernel must be 'linear' or 'rbf', got {self.kernel!r}")
        self.mean = np.asarray(self.mean, dtype=np.float64).reshape(-1)
        self.scale = np.asarray(self.scale, dtype=np.float64).reshape(-1)
        self.scale = np.where(self.scale > 0, self.scale, 1.0)
        self.intercept = float(np.asarray(self.intercept))
        self.gamma = float(np.asarray(self.gamma))
        f = len(self.mean)
        self.support_vectors = np.asarray(self.support_vectors, dtype=np.float64).reshape(-1, f)
        self.dual_coef = np.asarray(self.dual_coef, dtype=np.float64).reshape(-1)
        if self.kernel == "linear":
            if self.coef is None:
                self.coef = self.dual_coef @ self.support_vectors
            self.coef = np.asarray(self.coef, dtype=np.float64).reshape(f)
        elif len(self.dual_coef) != len(self.support_vectors) or not len(self.dual_coef):
            raise ModelFileError("an RBF HAF model needs as many dual coefficients as support vectors (> 0)")
        self._sv_sq = np.einsum("ij,ij->i", self.support_vectors, self.support_vectors)

    @property
    def n_features(self) -> int:
        """Length of the HAF vectors the model expects."""
        return len(self.mean)

    def decision_function(self, X: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """``(M,)`` SVM decision values of HAF vectors ``X`` ``(M, F)``; > 0 = good grasp.

        Float32 input is evaluated in float32 (about twice as fast; values agree to ~1e-4).
        """
        X = np.asarray(X)
        if X.ndim != 2 or X.shape[1] != self.n_features:
            raise InvalidParameterError(f"X must be (M, {self.n_features}), got {X.shape}")
        return self.decision_function_t(X.T, chunk=chunk)

    def decision_function_t(self, Xt: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """Decision values of feature-major HAF vectors ``Xt`` ``(F, M)`` (no transpose needed)."""
        Xt = np.asarray(Xt)
        if Xt.ndim != 2 or Xt.shape[0] != self.n_features:
            raise InvalidParameterError(f"Xt must be ({self.n_features}, M), got {Xt.shape}")
        single = Xt.dtype == np.float32
        ft = np.float32 if single else np.float64
        p = self._f32 if single else {"mean": self.mean, "scale": self.scale, "coef": self.coef,
                                      "sv": self.support_vectors, "sv_sq": self._sv_sq, "dual": self.dual_coef}
        Zt = Xt.astype(ft, copy=True)
        Zt -= p["mean"][:, None]
        Zt /= p["scale"][:, None]
        if self.kernel == "linear":
            return (p["coef"] @ Zt).astype(np.float64) + self.intercept
        m = Zt.shape[1]
        out = np.empty(m)
        for s in range(0, m, chunk):  # bounded memory; one block for typical inputs
            z = Zt[:, s:s + chunk]
            K = p["sv"] @ z  # (S, m)
            K *= -2.0
            K += np.einsum("ij,ij->j", z, z)[None, :]
            K += p["sv_sq"][:, None]
            np.maximum(K, 0.0, out=K)
            K *= -self.gamma
            np.exp(K, out=K)
            out[s:s + chunk] = p["dual"] @ K + self.intercept
        return out

    @property
    def _f32(self) -> dict[str, np.ndarray]:
        if not hasattr(self, "_f32_cache"):
            c = {"mean": self.mean.astype(np.float32), "scale": self.scale.astype(np.float32),
                 "sv": np.ascontiguousarray(self.support_vectors, dtype=np.float32),
                 "sv_sq": self._sv_sq.astype(np.float32), "dual": self.dual_coef.astype(np.float32)}
            if self.coef is not None:
                c["coef"] = self.coef.astype(np.float32)
            self._f32_cache = c
        return self._f32_cache

    # -- files ------------------------------------------------------------------------
    def save(self, path: str | Path, *, sidecar: bool = True) -> None:
        """Write ``path`` (.npz, plain arrays) and, if asked, ``path`` with ``.json`` (the sidecar)."""
        from ..cloud.io import atomic_savez, atomic_write_bytes

        path = Path(path)
        sv = self.support_vectors.astype(np.float32) if self.kernel == "rbf" else self.support_vectors
        atomic_savez(
            path, format=np.array(_FORMAT), kernel=np.array(self.kernel), mean=self.mean, scale=self.scale,
            support_vectors=sv, dual_coef=self.dual_coef, intercept=np.array(self.intercept),
            gamma=np.array(self.gamma), coef=self.coef if self.coef is not None else np.zeros(0),
            meta_json=np.array(json.dumps(self.meta, sort_keys=True, default=_json_default)),
        )
        if sidecar:
            atomic_write_bytes(path.with_suffix(".json"), (json.dumps(self.meta, indent=2, sort_keys=True,
                                                                      default=_json_default) + "\n").encode())

    @classmethod
    def load(cls, path: str | Path) -> "HAFModel":
        """Read a model written by :meth:`save` (no pickle)."""
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["format"]) != _FORMAT:
                    raise ModelFileError(f"{path} is not a {_FORMAT} file (format {str(z['format'])!r})")
                coef = z["coef"]
                return cls(kernel=str(z["kernel"]), mean=z["mean"], scale=z["scale"],
                           support_vectors=z["support_vectors"], dual_coef=z["dual_coef"],
                           intercept=z["intercept"], gamma=z["gamma"], coef=coef if coef.size else None,
                           meta=json.loads(str(z["meta_json"])))
        except (OSError, KeyError, ValueError) as exc:
            raise ModelFileError(f"cannot read HAF model {path}: {exc}") from None


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)
