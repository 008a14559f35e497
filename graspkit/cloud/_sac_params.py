"""Parameters (:class:`SACParams`) and result info (:class:`SACInfo`) of :func:`graspkit.cloud.sac.fit`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, UnknownMethodError

__all__ = ["SACParams", "SACInfo", "METHODS"]

#: The seven estimators, as the thesis lists them (PCL's SAC_* constants, lower case).
METHODS = ("ransac", "lmeds", "msac", "rransac", "rmsac", "mlesac", "prosac")


@dataclass(frozen=True)
class SACParams:
    """Settings of the sample-consensus kernel.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`; the thesis uses ``"prosac"``.
    threshold : float
        Inlier threshold on the residual, metres (for models mixing in the normal angle, on the
        weighted mix).  LMedS does not use it: it derives its own from the robust sigma.
    max_iterations : int
        Most hypotheses scored (PCL ``setMaxIterations``; 1000 like PCL's default).
    confidence : float in (0, 1)
        Probability of having drawn at least one all-inlier sample when the loop stops.
    batch_size : int
        Most hypotheses drawn and scored per NumPy call.  Batches start at 8 and double up to
        this size, the adaptive termination being checked between batches (measured: see
        ``docs/sac.md``).
    max_draws : int or None
        Hard cap on minimal samples drawn, degenerate ones included; default
        ``10 * max_iterations`` (PCL's ``max_skip``).
    min_inliers : int or None
        Fewest inliers of an accepted model; default ``min_samples + 1``.
    refit : bool
        Least-squares refit on the inliers, then recount (up to ``refit_rounds`` times).
    refit_rounds : int
    pretest_size : int
        ``d`` of the T(d,d) pre-test of RRANSAC / RMSAC (1 is Matas & Chum's optimum).
    em_iterations : int
        EM steps on the mixing ratio per MLESAC hypothesis.

    References
    ----------
    Thesis section 3.1.3.
    """

    method: str = "prosac"
    threshold: float = 0.01
    max_iterations: int = 1000
    confidence: float = 0.99
    batch_size: int = 64
    max_draws: int | None = None
    min_inliers: int | None = None
    refit: bool = True
    refit_rounds: int = 3
    pretest_size: int = 1
    em_iterations: int = 5

    def __post_init__(self) -> None:
        method = str(self.method).lower()
        if method not in METHODS:
            raise UnknownMethodError(f"unknown sample-consensus method {self.method!r}; valid: {list(METHODS)}")
        object.__setattr__(self, "method", method)
        thr = _as_float(self.threshold, "threshold")
        if not (math.isfinite(thr) and thr > 0):
            raise InvalidParameterError(f"threshold must be a finite distance > 0 (metres), got {self.threshold!r}")
        object.__setattr__(self, "threshold", thr)
        conf = _as_float(self.confidence, "confidence")
        if not 0.0 < conf < 1.0:
            raise InvalidParameterError(f"confidence must be in the open interval (0, 1), got {self.confidence!r}")
        object.__setattr__(self, "confidence", conf)
        for name, lo in (("max_iterations", 1), ("batch_size", 1), ("refit_rounds", 0), ("pretest_size", 1), ("em_iterations", 1)):
            object.__setattr__(self, name, _as_int(getattr(self, name), name, lo))
        if self.max_draws is not None:
            object.__setattr__(self, "max_draws", _as_int(self.max_draws, "max_draws", 1))
        if self.min_inliers is not None:
            object.__setattr__(self, "min_inliers", _as_int(self.min_inliers, "min_inliers", 1))

    @property
    def draws_cap(self) -> int:
        """The hard cap on drawn samples."""
        return self.max_draws if self.max_draws is not None else 10 * self.max_iterations


def _as_float(value: Any, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from None


def _as_int(value: Any, name: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) and not (
        isinstance(value, float) and value.is_integer()
    ):
        raise InvalidParameterError(f"{name} must be an integer >= {lo}, got {value!r}")
    if int(value) < lo:
        raise InvalidParameterError(f"{name} must be an integer >= {lo}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class SACInfo:
    """What a :func:`fit` did.

    Attributes
    ----------
    method, model : str
    iterations : int
        Hypotheses generated from non-degenerate samples (pre-test rejects included).
    n_inliers : int
        Inliers of the returned model (0 when none was found).
    score : float
        Higher is better: minus the method's cost (inlier count for RANSAC / RRANSAC / PROSAC,
        minus the truncated quadratic sum for MSAC / RMSAC, minus the squared median residual for
        LMedS, the log-likelihood for MLESAC).
    reason : str
        Why the loop stopped, or why there is no model.
    elapsed_s : float
        Wall time of the call, seconds.
    draws : int
        Minimal samples drawn, degenerate ones included.
    n_evaluated : int
        Hypotheses scored on the whole cloud (fewer than ``iterations`` for RRANSAC / RMSAC).
    n_points : int
        Finite points considered.
    threshold : float
        Inlier threshold used for the returned mask (LMedS: derived, ``2.5 * sigma``).
    sigma : float
        LMedS robust sigma, MLESAC inlier sigma (metres); NaN otherwise.
    inlier_ratio : float
        ``n_inliers / n_points``.
    converged : bool
        Stopped by the adaptive termination (not by ``max_iterations`` or the draw cap).
    refined : bool
        The least-squares refit was kept.
    found : bool
        A model was returned.
    extra : dict
        Estimator specifics: PROSAC's final sampling-set size ``sampling_set``.
    """

    method: str
    iterations: int
    n_inliers: int
    score: float
    reason: str
    elapsed_s: float
    model: str = ""
    draws: int = 0
    n_evaluated: int = 0
    n_points: int = 0
    threshold: float = float("nan")
    sigma: float = float("nan")
    inlier_ratio: float = 0.0
    converged: bool = False
    refined: bool = False
    found: bool = False
    extra: dict[str, Any] = field(default_factory=dict)
