"""One sample-consensus kernel with seven estimators: RANSAC, LMedS, MSAC, RRANSAC, RMSAC, MLESAC, PROSAC.

The estimators are options of a single loop (:func:`fit`), built from three parts:

* a **sampler**: uniform minimal samples, or PROSAC's progressively growing top-ranked sets;
* an optional **pre-test**: the T(d,d) test of randomized RANSAC (RRANSAC, RMSAC) on ``d``
  random points per hypothesis, before the hypothesis is scored on the whole cloud;
* a **cost**: inlier count (RANSAC, RRANSAC, PROSAC), truncated quadratic (MSAC, RMSAC), median
  residual (LMedS), or the negative log-likelihood of an inlier-Gaussian / outlier-uniform
  mixture whose mixing ratio is fitted by EM (MLESAC).

Every estimator shares the same vectorised hot path (a batch of hypotheses drawn, estimated and
scored against all points per NumPy call, e.g. one ``(H, 4) @ (4, N)`` product for planes), the
same adaptive termination (iterations from the inlier ratio and the confidence, checked between
batches), a hard cap on draws including degenerate ones, and the same final least-squares refit on
the inliers followed by a recount.

References
----------
Thesis section 3.1.3 (the PCL estimators SAC_RANSAC ... SAC_PROSAC; PROSAC chosen after Choi & Yu's
comparison).  Fischler & Bolles 1981 (RANSAC); Rousseeuw 1984 (LMedS); Torr & Zisserman 2000
(MSAC, MLESAC); Matas & Chum 2004 (R-RANSAC, the T(d,d) test); Chum & Matas 2005 (PROSAC).
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, UnknownMethodError
from .models import MODELS, PreparedPoints, SACModel, make_model
from .types import Cloud, PointsLike, as_cloud, as_points

__all__ = ["fit", "extract_models", "SACParams", "SACInfo", "METHODS", "MODEL_NAMES"]

#: The seven estimators, as the thesis lists them (PCL's SAC_* constants, lower case).
METHODS = ("ransac", "lmeds", "msac", "rransac", "rmsac", "mlesac", "prosac")
#: Names of the built-in models.
MODEL_NAMES = tuple(MODELS)

# Upper bound on hypotheses x points evaluated per NumPy call (memory: 8 bytes each, a few temporaries).
_MAX_ELEMENTS = 1 << 21
# First batch; each next batch doubles, up to ``batch_size`` (easy scenes stop after a few
# hypotheses, hard ones get large, cheap-per-hypothesis batches).
_FIRST_BATCH = 8
# Smallest batch once the adaptive termination says few iterations remain.
_MIN_BATCH = 8
# Consistency factor of LMedS: inliers are residuals within this many robust sigmas.
_LMEDS_SIGMAS = 2.5
# MLESAC takes the inlier threshold as this many standard deviations of the inlier Gaussian.
_MLESAC_SIGMAS = 2.0
# MLESAC fits its mixing ratio by EM on a random subset of this many points.
_MLESAC_EM_POINTS = 2048
# Hypotheses x points per residual block of the blocked scoring (cache-sized temporaries).
_BLOCK_ELEMENTS = 1 << 16
# A refit is kept when its cost is at most this much (relative) worse than the best hypothesis.
_REFIT_TOLERANCE = 0.02
# The least-squares refit uses at most this many inliers (evenly spaced in input order).
_REFIT_MAX_POINTS = 50_000


# ----------------------------------------------------------------------------------------------
# parameters and result info
# ----------------------------------------------------------------------------------------------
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


# ----------------------------------------------------------------------------------------------
# costs
# ----------------------------------------------------------------------------------------------
class _Cost:
    """Cost of hypotheses from their residuals; lower is better.

    A blockable cost is a sum over points: the kernel feeds it ``(H, B)`` residual blocks
    (:meth:`block`) and adds up the partial costs, so no ``(H, N)`` array is ever formed.
    """

    blockable = True

    def __init__(self, threshold: float, n_points: int, min_samples: int, extent: float, sp: SACParams) -> None:
        self.threshold = threshold
        self.n = n_points
        self.p = min_samples
        self.extent = extent
        self.sp = sp
        self.sigma = float("nan")

    def start(self, arr: np.ndarray, mdl: Any, rng: np.random.Generator, prep: PreparedPoints) -> None:
        """Per-batch setup before the blocks of ``arr``'s residuals arrive."""

    def block(self, R: np.ndarray) -> np.ndarray:
        """``(H,)`` partial costs of a residual block; may overwrite ``R``."""
        raise InvalidParameterError("abstract cost")  # pragma: no cover

    def inlier_threshold(self, r: np.ndarray) -> float:
        """Threshold for the inlier mask of one model with residuals ``r (N,)``."""
        return self.threshold

    def buffer(self, name: str, shape: tuple[int, ...], dtype: Any) -> np.ndarray:
        """A reusable C-contiguous scratch array of ``shape`` (contents undefined)."""
        bufs = self.__dict__.setdefault("_buffers", {})
        size = int(np.prod(shape))
        buf = bufs.get(name)
        if buf is None or buf.size < size or buf.dtype != np.dtype(dtype):
            buf = np.empty(size, dtype=dtype)
            bufs[name] = buf
        return buf[:size].reshape(shape)


class _CountCost(_Cost):
    """RANSAC: minus the number of residuals within the threshold."""

    def block(self, R: np.ndarray) -> np.ndarray:
        mask = np.less_equal(R, self.threshold, out=self.buffer("mask", R.shape, bool))
        return -np.count_nonzero(mask, axis=1).astype(np.float64)


class _TruncatedQuadraticCost(_Cost):
    """MSAC: ``sum(min(r^2, t^2))``."""

    def block(self, R: np.ndarray) -> np.ndarray:
        np.minimum(R, self.threshold, out=R)
        R *= R
        return R.sum(axis=1)


class _MedianCost(_Cost):
    """LMedS: the median squared residual; inliers within 2.5 robust sigmas.

    Not blockable: each hypothesis needs its full residual row for the median.
    """

    blockable = False

    def block(self, R: np.ndarray) -> np.ndarray:
        k = (R.shape[1] - 1) // 2
        R.partition(k, axis=1)
        med = R[:, k]
        return med * med

    def inlier_threshold(self, r: np.ndarray) -> float:
        k = (len(r) - 1) // 2
        med_sq = float(np.partition(r, k)[k]) ** 2
        dof = max(self.n - self.p, 1)
        self.sigma = 1.4826 * (1.0 + 5.0 / dof) * math.sqrt(med_sq)
        return max(_LMEDS_SIGMAS * self.sigma, 1e-12)


class _MLECost(_Cost):
    """MLESAC: minus the log-likelihood of an inlier Gaussian + outlier uniform mixture.

    The Gaussian has ``sigma = threshold / 2``; the uniform spans the cloud's bounding-box diagonal.
    Each hypothesis's mixing ratio ``gamma`` is fitted by EM (``em_iterations`` steps from 0.5)
    on a fixed random subset of at most 2048 points; the log-likelihood sums over all points.
    """

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.sigma = self.threshold / _MLESAC_SIGMAS
        self.uniform = 1.0 / max(self.extent, 10.0 * self.threshold)
        self.gamma = np.full((1, 1), 0.5)
        self.subset: PreparedPoints | None = None

    def _density(self, R: np.ndarray) -> np.ndarray:
        """In place: the inlier Gaussian density of residuals ``R``."""
        s = self.sigma
        R *= 1.0 / s
        R *= R
        R *= -0.5
        # exp(-40) is ~1e-17 of the peak, negligible beside the uniform term; clamping keeps exp
        # off its (many times slower) underflow path for far outliers
        np.maximum(R, -40.0, out=R)
        np.exp(R, out=R)
        R *= 1.0 / (math.sqrt(2.0 * math.pi) * s)
        return R

    def start(self, arr: np.ndarray, mdl: Any, rng: np.random.Generator, prep: PreparedPoints) -> None:
        if self.subset is None:
            n_sub = min(prep.n, _MLESAC_EM_POINTS)
            idx = np.sort(rng.choice(prep.n, size=n_sub, replace=False)) if n_sub < prep.n else np.arange(prep.n)
            self.subset = PreparedPoints(prep.points[idx], None if prep.normals is None else prep.normals[idx])
        G = self._density(mdl.residuals(arr, self.subset))
        u = self.uniform
        gamma = np.full((len(arr), 1), 0.5)
        work = np.empty_like(G)
        for _ in range(self.sp.em_iterations):
            # responsibilities p_in = g G / (g G + (1 - g) u); gamma = mean(p_in)
            np.multiply(G, gamma, out=work)
            work += (1.0 - gamma) * u
            np.divide(G, work, out=work)
            gamma = gamma * work.mean(axis=1, keepdims=True)
        self.gamma = np.clip(gamma, 0.0, 1.0)

    def block(self, R: np.ndarray) -> np.ndarray:
        G = self._density(R)
        G *= self.gamma
        G += (1.0 - self.gamma) * self.uniform
        np.log(G, out=G)
        return -G.sum(axis=1)


@dataclass(frozen=True)
class _Method:
    sampler: str  # "uniform" or "prosac"
    cost: type[_Cost]
    pretest: bool = False


_METHODS: dict[str, _Method] = {
    "ransac": _Method("uniform", _CountCost),
    "msac": _Method("uniform", _TruncatedQuadraticCost),
    "lmeds": _Method("uniform", _MedianCost),
    "mlesac": _Method("uniform", _MLECost),
    "rransac": _Method("uniform", _CountCost, pretest=True),
    "rmsac": _Method("uniform", _TruncatedQuadraticCost, pretest=True),
    "prosac": _Method("prosac", _CountCost),
}


# ----------------------------------------------------------------------------------------------
# samplers
# ----------------------------------------------------------------------------------------------
def _distinct_samples(rng: np.random.Generator, h: int, s: int, n: np.ndarray | int) -> np.ndarray:
    """``(h, s)`` indices, distinct within each row, uniform in ``[0, n)`` (``n`` per row or shared).

    Vectorised over rows; the loop runs over the ``s`` sample slots only.
    """
    picked = np.empty((h, 0), dtype=np.intp)
    for j in range(s):
        r = (rng.random(h) * (np.asarray(n) - j)).astype(np.intp)
        for i in range(j):  # shift past the earlier picks, in ascending order
            r += r >= picked[:, i]
        picked = np.sort(np.column_stack([picked, r]), axis=1)
    return picked


class _UniformSampler:
    def __init__(self, n_points: int, s: int) -> None:
        self.n, self.s = n_points, s

    def draw(self, rng: np.random.Generator, h: int, t0: int) -> np.ndarray:
        return _distinct_samples(rng, h, self.s, self.n)

    def set_size(self, t: int) -> int:
        return self.n


class _ProsacSampler:
    """PROSAC: the t-th sample comes from the top ``n(t)`` points of the ranking.

    The growth follows Chum & Matas' schedule ``T_n = T_N * C(n, m) / C(N, m)`` with
    ``T_N = max_iterations``: ``n(t)`` is the largest ``n`` with ``T_n <= t``, so the sampling set
    grows from the best-ranked points to the whole cloud by the last iteration, where PROSAC
    becomes RANSAC.  (The paper rounds ``T'_n`` up, letting ``n`` grow by at most one point per
    draw, which with 10^4-10^5 points would confine a 1000-iteration run to the top 0.1 %.)
    """

    def __init__(self, keys: np.ndarray, s: int, t_n: int) -> None:
        self.keys = keys  # lower = better
        self.N, self.s, self.t_n = len(keys), s, max(int(t_n), 1)
        self.order = np.empty(0, dtype=np.intp)

    def _log_growth(self, n: np.ndarray) -> np.ndarray:
        """``log(C(n, m) / C(N, m))`` for float ``n >= m``."""
        out = np.zeros_like(n)
        for i in range(self.s):
            out += np.log((n - i) / (self.N - i))
        return out

    def sizes(self, t: np.ndarray) -> np.ndarray:
        """``n(t)`` for draws ``t`` (1-based): the largest ``n`` with ``T_n <= t`` (bisection)."""
        target = np.log(np.minimum(np.asarray(t, dtype=np.float64), self.t_n) / self.t_n)
        lo = np.full(target.shape, float(self.s))  # invariant: T_lo <= t or lo == m
        hi = np.full(target.shape, float(self.N))
        done = self._log_growth(hi) <= target
        lo[done] = hi[done]
        while np.any(hi - lo > 1):
            mid = np.floor(0.5 * (lo + hi))
            ok = self._log_growth(mid) <= target
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        return lo.astype(np.intp)

    def set_size(self, t: int) -> int:
        """``n(t)`` for the t-th draw."""
        return int(self.sizes(np.array([max(t, 1)]))[0])

    def top(self, n: int) -> np.ndarray:
        """Indices of the ``n`` best-ranked points, best first (sorted lazily)."""
        if n > len(self.order):
            k = min(self.N, max(n, 2 * len(self.order)))
            if k >= self.N:
                self.order = np.argsort(self.keys)
            else:  # only the top k need an order: partition first (deterministic, not stable)
                part = np.argpartition(self.keys, k - 1)[:k]
                self.order = part[np.argsort(self.keys[part])]
        return self.order[:n]

    def draw(self, rng: np.random.Generator, h: int, t0: int) -> np.ndarray:
        n_rows = self.sizes(np.arange(t0 + 1, t0 + h + 1))
        order = self.top(int(n_rows[-1]))
        return order[_distinct_samples(rng, h, self.s, n_rows)]


# ----------------------------------------------------------------------------------------------
# user-model adapter
# ----------------------------------------------------------------------------------------------
class _UserModel:
    """Wraps a duck-typed user model (one sample / one model per call) for the batched kernel."""

    def __init__(self, model: Any) -> None:
        for attr in ("min_samples", "estimate", "residuals"):
            if not hasattr(model, attr):
                raise InvalidParameterError(
                    f"model object {model!r} lacks {attr!r}; a model needs min_samples, estimate(sample_points, "
                    f"sample_normals=None) and residuals(params, points, normals=None)"
                )
        self.model = model
        self.min_samples = _as_int(model.min_samples, "model.min_samples", 1)
        self.needs_normals = bool(getattr(model, "needs_normals", False))
        self.uses_normals = True  # passed on whenever given: the kernel cannot tell
        self.name = str(getattr(model, "name", type(model).__name__))

    def estimate(self, P: np.ndarray, Nm: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        out = np.empty(len(P), dtype=object)
        valid = np.zeros(len(P), dtype=bool)
        degenerate = getattr(self.model, "is_degenerate", None)
        for h in range(len(P)):  # user models are not batched
            if degenerate is not None and degenerate(P[h]):
                continue
            res = self.model.estimate(P[h], None if Nm is None else Nm[h])
            if res is None or res is False:
                continue
            if res is True:
                res = getattr(self.model, "params", None)
                if res is None:
                    continue
            out[h], valid[h] = res, True
        return out, valid

    def residuals(self, arr: np.ndarray, prep: PreparedPoints, out: np.ndarray | None = None) -> np.ndarray:
        res = np.empty((len(arr), prep.n)) if out is None else out
        for h, p in enumerate(arr):  # user models score one hypothesis per call
            res[h] = np.abs(np.asarray(self.model.residuals(p, prep.points, prep.normals), dtype=np.float64).reshape(prep.n))
        return res

    def refit(self, pts: np.ndarray, nrm: np.ndarray | None, init: Any) -> Any:
        fn = getattr(self.model, "refit", None)
        return None if fn is None else fn(pts, nrm, init)

    def from_array(self, p: Any) -> Any:
        return p

    def to_row(self, p: Any) -> np.ndarray:
        out = np.empty(1, dtype=object)
        out[0] = p
        return out


class _BuiltinModel:
    """Thin view of a :class:`SACModel` with the kernel's calling convention."""

    def __init__(self, model: SACModel) -> None:
        self.model = model
        self.min_samples = model.min_samples
        self.needs_normals = model.needs_normals
        self.uses_normals = model.needs_normals or float(getattr(model, "normal_distance_weight", 0.0)) > 0.0
        self.name = model.name

    def estimate(self, P: np.ndarray, Nm: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        return self.model.estimate(P, Nm)

    def residuals(self, arr: np.ndarray, prep: PreparedPoints, out: np.ndarray | None = None) -> np.ndarray:
        return self.model._residuals_batch(arr, prep, out)

    def refit(self, pts: np.ndarray, nrm: np.ndarray | None, init: Any) -> Any:
        return self.model.refit(pts, nrm, init=init)

    def from_array(self, row: np.ndarray) -> Any:
        return self.model.from_array(row)

    def to_row(self, p: Any) -> np.ndarray:
        return np.asarray(p.as_array(), dtype=np.float64)


def _resolve_model(model: Any, model_kwargs: dict[str, Any]) -> _BuiltinModel | _UserModel:
    if isinstance(model, str):
        return _BuiltinModel(make_model(model, **model_kwargs))
    if model_kwargs:
        raise InvalidParameterError(
            f"model options {sorted(model_kwargs)} only apply to a model given by name; configure the "
            f"model object {model!r} instead"
        )
    if isinstance(model, SACModel):
        return _BuiltinModel(model)
    if isinstance(model, type) and issubclass(model, SACModel):
        return _BuiltinModel(model())
    return _UserModel(model)


# ----------------------------------------------------------------------------------------------
# the kernel
# ----------------------------------------------------------------------------------------------
def _iterations_needed(ratio: float, s: int, confidence: float) -> float:
    """RANSAC's ``log(1 - confidence) / log(1 - ratio^s)``."""
    p_good = ratio**s
    if p_good >= 1.0:
        return 1.0
    if p_good <= 0.0:
        return math.inf
    return math.ceil(math.log(1.0 - confidence) / math.log1p(-p_good))


def _prepare_inputs(
    points: PointsLike, normals: Any, scores: Any, needs_normals: bool, uses_normals: bool
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray, int, np.ndarray | None]:
    """Finite points, their normals / scores / curvature, and the input-row index of each.

    Normals (given, or the cloud's ``normals`` field) are kept only when the model uses them;
    then rows with non-finite normals are dropped too.
    """
    cloud = as_cloud(points)
    n_in = len(cloud)
    if normals is not None and np.shape(normals) != (n_in, 3):
        raise InvalidParameterError(f"normals must have shape ({n_in}, 3) like the points, got {np.shape(normals)}")
    if normals is None:
        normals = cloud.normals
    if not uses_normals:
        normals = None
    curvature = cloud.fields.get("curvature")
    keep = _finite_rows(cloud.points)
    nrm = None
    if normals is not None:
        nrm = np.asarray(normals, dtype=np.float64)
        if nrm.shape != (n_in, 3):
            raise InvalidParameterError(f"normals must have shape ({n_in}, 3) like the points, got {nrm.shape}")
        with np.errstate(invalid="ignore", over="ignore"):
            norm = np.sqrt(np.einsum("ij,ij->i", nrm, nrm))
        keep = keep & np.isfinite(norm) & (norm > 1e-12)
    elif needs_normals:
        raise InvalidParameterError(
            "this model needs normals=(N, 3) (e.g. graspkit.cloud.normals.estimate_normals(points))"
        )
    sc = None
    if scores is not None:
        sc = np.asarray(scores, dtype=np.float64).reshape(-1)
        if sc.shape != (n_in,):
            raise InvalidParameterError(f"scores must have shape ({n_in},) like the points, got {np.shape(scores)}")
    index = np.flatnonzero(keep)
    if len(index) == n_in:
        pts = as_points(cloud.points, name="points", min_points=0)
    else:
        pts = as_points(cloud.points[index], name="points", min_points=0) if len(index) else np.empty((0, 3))
    if nrm is not None:
        nrm = nrm[index] / norm[index, None]
    if sc is not None:
        sc = sc[index]
    curv = None
    if curvature is not None and np.shape(curvature)[:1] == (n_in,):
        curv = np.asarray(curvature, dtype=np.float64).reshape(n_in, -1)[:, 0][index]
    return pts, nrm, sc, index, n_in, curv


def _single_threaded_blas() -> contextlib.AbstractContextManager[Any]:
    """Run BLAS on one thread: the kernel's products are small ((H, 4) @ (4, B) blocks), where
    OpenBLAS's threads only add synchronisation, and on a loaded machine their spinning made the
    whole fit 3-4x slower.  The limit is process-wide; ``graspkit._threads.blas_limit`` keeps it
    correct when several threads fit at once."""
    from .._threads import blas_limit

    return blas_limit(1)


def _finite_rows(arr: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: rows of an ``(N, 3)`` array with three finite values (column-wise, fast)."""
    return np.isfinite(arr[:, 0]) & np.isfinite(arr[:, 1]) & np.isfinite(arr[:, 2])


def _prosac_keys(prep: PreparedPoints, scores: np.ndarray | None, curvature: np.ndarray | None, model_name: str) -> np.ndarray:
    """Sort keys (lower = better) of the PROSAC ranking.

    ``scores`` (higher = better) when given; else for a plane the curvature (low first) when the
    cloud carries a ``curvature`` field; else the distance to the centroid (closer first).
    """
    if scores is not None:
        return np.where(np.isfinite(scores), -scores, np.inf)
    if model_name == "plane" and curvature is not None and np.isfinite(curvature).any():
        return np.where(np.isfinite(curvature), curvature, np.inf)
    T = prep.T  # (3, N): reductions along the long axis are the fast ones
    d = T - T.mean(axis=1, keepdims=True)
    d *= d
    return d.sum(axis=0)


def fit(
    points: PointsLike,
    model: Any = "plane",
    *,
    method: str = "prosac",
    threshold: float = 0.01,
    max_iterations: int = 1000,
    confidence: float = 0.99,
    normals: Any = None,
    scores: Any = None,
    rng: None | int | np.random.Generator = None,
    batch_size: int = 64,
    max_draws: int | None = None,
    min_inliers: int | None = None,
    refit: bool = True,
    sac_params: SACParams | None = None,
    **model_kwargs: Any,
) -> tuple[Any, np.ndarray, SACInfo]:
    """Fit one model to a point cloud by sample consensus.

    Parameters
    ----------
    points : (N, 3) float, Cloud or Open3D / trimesh cloud
        Points in metres; NaN rows are ignored (never inliers).  A :class:`Cloud` supplies its
        ``normals`` and, for the PROSAC ranking of a plane, its ``curvature`` field.
    model : {"plane", "cylinder", "sphere", "line"} or model object
        See :mod:`graspkit.cloud.models`.
    method : str
        ``"ransac"``, ``"lmeds"``, ``"msac"``, ``"rransac"``, ``"rmsac"``, ``"mlesac"`` or
        ``"prosac"`` (the thesis's choice, the default).
    threshold : float
        Inlier threshold on the residual, metres (> 0).
    max_iterations : int
        Most hypotheses scored (>= 1).
    confidence : float in (0, 1)
        For the adaptive termination.
    normals : (N, 3) float, optional
        Unit normals; required by the cylinder, used by models with a ``normal_distance_weight``
        and by ``from_normals`` planes, ignored otherwise.  When used, rows with non-finite
        normals are ignored.
    scores : (N,) float, optional
        PROSAC ranking, higher = more likely an inlier.  Default: low curvature first for a plane
        when the cloud has a ``curvature`` field, else closeness to the centroid.
    rng : None, int or numpy Generator
    batch_size : int
        Most hypotheses per NumPy call; batches start at 8 and double up to it.
    max_draws : int, optional
        Hard cap on samples drawn including degenerate ones (default ``10 * max_iterations``).
    min_inliers : int, optional
        Fewest inliers of an accepted model (default ``min_samples + 1``).
    refit : bool
        Final least-squares refit on the inliers.
    sac_params : SACParams, optional
        All kernel settings at once; when given it replaces ``method`` ... ``refit``.
    **model_kwargs
        Options of a model given by name, e.g. ``normal_distance_weight=0.1``,
        ``radius_limits=(0.02, 0.1)``, ``axis=(0, 0, 1)`` with ``eps_angle=0.1`` or
        ``angle_range=(a, b)``, ``from_normals=True`` (plane).

    Returns
    -------
    params : PlaneParams, CylinderParams, SphereParams, LineParams (or the user model's) or None
        None when no model was found.
    inlier_mask : (N,) bool
        Over the input rows.
    info : SACInfo

    Raises
    ------
    InvalidParameterError
        ``threshold <= 0``, ``max_iterations < 1``, ``confidence`` outside (0, 1), missing or
        mis-shaped normals / scores, bad model options.
    UnknownMethodError
        Unknown method or model name (the message lists the valid ones).
    InvalidCloudError
        Points that are not an ``(N, 3)`` array.

    References
    ----------
    Thesis section 3.1.3 (CNA fits a plane or a cylinder with PCL's SAC_PROSAC).
    """
    t_start = time.perf_counter()
    if sac_params is None:
        sp = SACParams(
            method=method,
            threshold=threshold,
            max_iterations=max_iterations,
            confidence=confidence,
            batch_size=batch_size,
            max_draws=max_draws,
            min_inliers=min_inliers,
            refit=refit,
        )
    elif isinstance(sac_params, SACParams):
        sp = sac_params
    else:
        raise InvalidParameterError(f"sac_params must be a SACParams, got {type(sac_params).__name__}")
    mdl = _resolve_model(model, model_kwargs)
    from ..planners import as_rng

    gen = as_rng(rng)
    pts, nrm, sc, index, n_in, curv = _prepare_inputs(points, normals, scores, mdl.needs_normals, mdl.uses_normals)
    with _single_threaded_blas():
        return _fit_prepared(pts, nrm, sc, curv, index, n_in, mdl, sp, gen, t_start)


def _empty(n_in: int, sp: SACParams, mdl: Any, reason: str, t_start: float, **extra: Any) -> tuple[None, np.ndarray, SACInfo]:
    info = SACInfo(
        method=sp.method,
        iterations=int(extra.pop("iterations", 0)),
        n_inliers=0,
        score=float("-inf"),
        reason=reason,
        elapsed_s=time.perf_counter() - t_start,
        model=mdl.name,
        found=False,
        **extra,
    )
    return None, np.zeros(n_in, dtype=bool), info


def _fit_prepared(
    pts: np.ndarray,
    nrm: np.ndarray | None,
    sc: np.ndarray | None,
    curv: np.ndarray | None,
    index: np.ndarray,
    n_in: int,
    mdl: Any,
    sp: SACParams,
    rng: np.random.Generator,
    t_start: float,
) -> tuple[Any, np.ndarray, SACInfo]:
    M, s = len(pts), mdl.min_samples
    if M < s:
        return _empty(n_in, sp, mdl, f"only {M} usable point(s), fewer than the minimal sample of {s} for a {mdl.name}", t_start, n_points=M)
    prep = PreparedPoints(pts, nrm)
    lo, hi = prep.T.min(axis=1), prep.T.max(axis=1)
    extent = float(np.linalg.norm(hi - lo))
    if extent <= 1e-12 * max(1.0, float(np.abs(hi).max())):
        return _empty(n_in, sp, mdl, f"all {M} points are identical: no {mdl.name} is defined", t_start, n_points=M)
    spec = _METHODS[sp.method]
    cost = spec.cost(sp.threshold, M, s, extent, sp)
    if spec.sampler == "prosac":
        sampler: Any = _ProsacSampler(_prosac_keys(prep, sc, curv, mdl.name), s, sp.max_iterations)
    else:
        sampler = _UniformSampler(M, s)

    if cost.blockable:
        chunk = sp.batch_size
        blocks = prep.blocks(max(_BLOCK_ELEMENTS // chunk, 256))
    else:  # full residual rows, at most _MAX_ELEMENTS at a time
        chunk = max(1, min(sp.batch_size, _MAX_ELEMENTS // max(M, 1)))
        blocks = []

    def score(arr: np.ndarray) -> np.ndarray:
        """``(H,)`` costs of hypotheses over all points."""
        if not cost.blockable or len(arr) * M <= _BLOCK_ELEMENTS * 4:
            cost.start(arr, mdl, rng, prep)
            return cost.block(mdl.residuals(arr, prep, prep.scratch("sac_full", len(arr))))
        cost.start(arr, mdl, rng, prep)
        total = np.zeros(len(arr))
        for bp in blocks:
            total += cost.block(mdl.residuals(arr, bp, bp.scratch("sac_residuals", len(arr))))
        return total

    d_pre = sp.pretest_size
    best_row: np.ndarray | None = None
    best_cost = math.inf
    best_res: np.ndarray | None = None
    k_needed = math.inf
    iterations = draws = evaluated = 0
    draws_cap = sp.draws_cap
    converged = False
    grow = min(_FIRST_BATCH, chunk)
    while iterations < sp.max_iterations and draws < draws_cap:
        if iterations >= k_needed:
            converged = True
            break
        remaining = sp.max_iterations - iterations
        if math.isfinite(k_needed):
            remaining = min(remaining, max(int(k_needed) - iterations, _MIN_BATCH))
        h = int(min(grow, remaining, draws_cap - draws))
        grow = min(2 * grow, chunk)
        idx = sampler.draw(rng, h, draws)
        draws += h
        arr, valid = mdl.estimate(pts[idx], None if nrm is None else nrm[idx])
        if not valid.any():
            continue
        arr = arr[valid]
        iterations += len(arr)
        if spec.pretest:
            pool = rng.integers(0, M, size=len(arr) * d_pre)
            Rp = mdl.residuals(arr, PreparedPoints(pts[pool], None if nrm is None else nrm[pool]))
            rows = np.arange(len(arr))[:, None]
            own = Rp[rows, rows * d_pre + np.arange(d_pre)]
            passed = (own <= sp.threshold).all(axis=1)
            if not passed.any():
                continue
            arr = arr[passed]
        c = score(arr)
        evaluated += len(arr)
        j = int(np.argmin(c))
        if c[j] < best_cost:
            best_cost, best_row = float(c[j]), arr[j : j + 1].copy()
            best_res = mdl.residuals(best_row, prep)[0]
        assert best_res is not None
        # adaptive termination from the best model so far
        thr = cost.inlier_threshold(best_res)
        in_mask = best_res <= thr
        ratio = float(np.count_nonzero(in_mask)) / M
        if spec.pretest:
            k_needed = _iterations_needed(ratio, s + d_pre, sp.confidence)
        else:
            k_needed = _iterations_needed(ratio, s, sp.confidence)
        if spec.sampler == "prosac":
            n_t = sampler.set_size(draws)
            top_ratio = float(np.count_nonzero(in_mask[sampler.top(n_t)])) / n_t
            k_needed = min(k_needed, _iterations_needed(top_ratio, s, sp.confidence))
    else:
        converged = iterations >= k_needed

    if best_row is None:
        if iterations == 0:
            why = (
                f"all {draws} minimal samples were degenerate or outside the model constraints "
                f"(collinear / coincident points, parallel normals?)"
            )
        else:
            why = f"all {iterations} hypotheses failed the T(d,d) pre-test"
        return _empty(n_in, sp, mdl, why, t_start, iterations=iterations, draws=draws, n_points=M)

    # final least-squares refit on the inliers, then recount
    assert best_res is not None
    thr = cost.inlier_threshold(best_res)
    inliers = best_res <= thr
    refined = False
    if sp.refit:
        cur_row, cur_cost, cur_res, cur_thr = best_row, best_cost, best_res, thr
        for _ in range(sp.refit_rounds):
            if np.count_nonzero(inliers) <= s:
                break
            sel = np.flatnonzero(inliers)
            if len(sel) > _REFIT_MAX_POINTS:
                sel = sel[np.linspace(0, len(sel) - 1, _REFIT_MAX_POINTS).astype(np.intp)]
            new = mdl.refit(pts[sel], None if nrm is None else nrm[sel], mdl.from_array(cur_row[0]))
            if new is None:
                break
            row = mdl.to_row(new)[None]
            r_new = mdl.residuals(row, prep)[0]
            cost.start(row, mdl, rng, prep)
            c_new = float(cost.block(r_new[None].copy())[0])
            if not c_new <= cur_cost + _REFIT_TOLERANCE * abs(cur_cost):
                break
            thr_new = cost.inlier_threshold(r_new)
            new_inliers = r_new <= thr_new
            same = np.array_equal(new_inliers, inliers)
            cur_row, cur_cost, cur_res, cur_thr, inliers = row, c_new, r_new, thr_new, new_inliers
            refined = True
            if same:
                break
        best_row, best_cost, best_res, thr = cur_row, cur_cost, cur_res, cur_thr
        if not refined:
            cost.inlier_threshold(best_res)  # restore sigma of the kept model

    n_inl = int(np.count_nonzero(inliers))
    min_inl = sp.min_inliers if sp.min_inliers is not None else s + 1
    common = dict(
        iterations=iterations,
        draws=draws,
        n_evaluated=evaluated,
        n_points=M,
        threshold=float(thr),
        sigma=float(cost.sigma),
    )
    if n_inl < min_inl:
        return _empty(
            n_in,
            sp,
            mdl,
            f"the best {mdl.name} has {n_inl} inlier(s), fewer than min_inliers={min_inl}",
            t_start,
            **common,
        )
    mask = np.zeros(n_in, dtype=bool)
    mask[index[inliers]] = True
    if converged:
        reason = f"converged: {iterations} iterations enough for confidence {sp.confidence}"
    elif iterations >= sp.max_iterations:
        reason = f"stopped at max_iterations={sp.max_iterations}"
    else:
        reason = f"stopped at the draw cap of {draws_cap} samples (many degenerate samples)"
    info = SACInfo(
        method=sp.method,
        score=-float(best_cost),
        n_inliers=n_inl,
        reason=reason,
        elapsed_s=time.perf_counter() - t_start,
        model=mdl.name,
        inlier_ratio=n_inl / M,
        converged=converged,
        refined=refined,
        found=True,
        extra={"sampling_set": sampler.set_size(draws)} if spec.sampler == "prosac" else {},
        **common,
    )
    return mdl.from_array(best_row[0]), mask, info


def extract_models(
    points: PointsLike,
    model: Any = "plane",
    *,
    n_models: int | None = None,
    min_inliers: int | None = None,
    normals: Any = None,
    scores: Any = None,
    rng: None | int | np.random.Generator = None,
    **fit_kwargs: Any,
) -> list[tuple[Any, np.ndarray]]:
    """Extract several models in turn (e.g. all planes of a scene), largest first.

    Each round fits on the points not yet assigned and removes the inliers.  It stops after
    ``n_models`` models, when no model reaches ``min_inliers``, or when fewer than ``min_inliers``
    points remain.

    Parameters
    ----------
    points : (N, 3) float or Cloud
    model : str or model object
    n_models : int, optional
        Most models to extract (default: until exhausted).
    min_inliers : int, optional
        Fewest inliers of an extracted model; default ``max(10 * min_samples, 1 % of the points)``.
    normals, scores, rng
        As in :func:`fit`.
    **fit_kwargs
        Passed on to :func:`fit` (``method``, ``threshold``, model options, ...).

    Returns
    -------
    list of (params, (N,) bool mask over the input rows)
        Sorted by inlier count, largest first; masks are disjoint.

    References
    ----------
    Thesis section 3.1.3 (the most prominent plane or cylinder of an object).
    """
    from ..planners import as_rng

    gen = as_rng(rng)
    cloud = as_cloud(points)
    n_in = len(cloud)
    if n_models is not None:
        n_models = _as_int(n_models, "n_models", 1)
    if normals is None:
        normals = cloud.normals
    nrm_all = None if normals is None else np.asarray(normals, dtype=np.float64)
    sc_all = None if scores is None else np.asarray(scores, dtype=np.float64).reshape(-1)
    curvature = cloud.fields.get("curvature")
    finite = _finite_rows(cloud.points)
    n_finite = int(np.count_nonzero(finite))
    probe = _resolve_model(model, {k: v for k, v in fit_kwargs.items() if k not in _FIT_KEYS})
    if min_inliers is None:
        min_inliers = max(10 * probe.min_samples, int(math.ceil(0.01 * n_finite)))
    min_inliers = _as_int(min_inliers, "min_inliers", 1)
    remaining = finite.copy()
    results: list[tuple[Any, np.ndarray]] = []
    while (n_models is None or len(results) < n_models) and np.count_nonzero(remaining) >= min_inliers:
        idx = np.flatnonzero(remaining)
        sub: Any = cloud.points[idx]
        if curvature is not None:
            sub = Cloud(sub, {"curvature": np.asarray(curvature)[idx]})
        params, mask, _ = fit(
            sub,
            model,
            normals=None if nrm_all is None else nrm_all[idx],
            scores=None if sc_all is None else sc_all[idx],
            rng=gen,
            min_inliers=min_inliers,
            **fit_kwargs,
        )
        if params is None:
            break
        full = np.zeros(n_in, dtype=bool)
        full[idx[mask]] = True
        results.append((params, full))
        remaining &= ~full
    results.sort(key=lambda pm: -int(np.count_nonzero(pm[1])))
    return results


_FIT_KEYS = {
    "method",
    "threshold",
    "max_iterations",
    "confidence",
    "batch_size",
    "max_draws",
    "refit",
    "sac_params",
}

