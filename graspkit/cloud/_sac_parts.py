"""Building blocks of the sample-consensus kernel: costs, samplers and model adapters.

:func:`graspkit.cloud.sac.fit` combines one sampler (uniform or PROSAC), one cost (count,
truncated quadratic, median or MLE mixture) and one model adapter (a built-in
:class:`~graspkit.cloud.models.SACModel` or a user model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from .models import PreparedPoints, SACModel, make_model
from ._sac_params import SACParams, _as_int

__all__ = ["msac_cost"]

# Consistency factor of LMedS: inliers are residuals within this many robust sigmas.
_LMEDS_SIGMAS = 2.5
# MLESAC takes the inlier threshold as this many standard deviations of the inlier Gaussian.
_MLESAC_SIGMAS = 2.0
# MLESAC fits its mixing ratio by EM on a random subset of this many points.
_MLESAC_EM_POINTS = 2048


def msac_cost(residuals: np.ndarray, threshold: float) -> float:
    """Mean truncated quadratic cost ``mean(min(r^2, t^2)) / t^2`` in [0, 1] of one model (MSAC's).

    Parameters
    ----------
    residuals : (N,) float
        Residuals of one model (m, or the model's residual unit).
    threshold : float
        Inlier threshold ``t`` (> 0), same unit.

    Returns
    -------
    float
        0 for a perfect fit, 1 when every point is an outlier or there are no points.
    """
    t = threshold
    return float(np.mean(np.minimum(residuals * residuals, t * t)) / (t * t)) if len(residuals) else 1.0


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
