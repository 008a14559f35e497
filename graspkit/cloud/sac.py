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
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from .._validate import as_rng
from ._sac_params import METHODS, SACInfo, SACParams, _as_int
from ._sac_parts import _METHODS, _ProsacSampler, _UniformSampler, _resolve_model, msac_cost
from .models import MODELS, REFIT_MAX_POINTS, PreparedPoints, even_subset
from .types import Cloud, PointsLike, as_cloud, as_points

__all__ = ["fit", "extract_models", "SACParams", "SACInfo", "METHODS", "MODEL_NAMES", "msac_cost"]

#: Names of the built-in models.
MODEL_NAMES = tuple(MODELS)

# Upper bound on hypotheses x points evaluated per NumPy call (memory: 8 bytes each, a few temporaries).
_MAX_ELEMENTS = 1 << 21
# First batch; each next batch doubles, up to ``batch_size`` (easy scenes stop after a few
# hypotheses, hard ones get large, cheap-per-hypothesis batches).
_FIRST_BATCH = 8
# Smallest batch once the adaptive termination says few iterations remain.
_MIN_BATCH = 8
# Hypotheses x points per residual block of the blocked scoring (cache-sized temporaries).
_BLOCK_ELEMENTS = 1 << 16
# A refit is kept when its cost is at most this much (relative) worse than the best hypothesis.
_REFIT_TOLERANCE = 0.02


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
            if len(sel) > REFIT_MAX_POINTS["inliers"]:
                sel = sel[even_subset(len(sel), REFIT_MAX_POINTS["inliers"])]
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
