"""Height Accumulated Features: the feature family as data, their batched evaluation, the
automatic candidate pool and F-score selection.

A feature is up to 4 rectangles of a 14 x 14 window with one weight each (thesis Eqs. 3.1-3.3):
``f = sum_i w_i r_i`` with ``r_i`` the sum of the heights inside rectangle ``i``.  Window rows
run along the closing direction of the fingers, columns along the jaws.  Rectangles are
half-open cell ranges ``[r0, r1) x [c0, c1)``.  A second kind, as in haf_grasping's last
features, tests symmetry: with ``r_0, r_1, r_2`` = (side, centre, side), it is
``min(r_1 - r_0, r_1 - r_2)`` when the centre is higher than both sides, else -1.

Evaluation gathers, for every window of every roll, the ``15 x 15`` integral-image lattice its
rectangles' corners lie on, in one ``take`` (thesis Eq. 3.5: 4 look-ups per region), and combines
the 4 corners of every region with their signs and weights through one precompiled sparse
corner-weight matrix (4 non-zeros per region), i.e. one sparse product for all features of all
windows.

References
----------
Thesis section 3.1.1, Figure 3.2, Eqs. 3.1-3.5; Chen and Lin, "Combining SVMs with various
feature selection strategies" (F-score), 2006.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, ModelFileError

__all__ = [
    "FeatureSet",
    "LINEAR",
    "SYMMETRY",
    "WINDOW",
    "window_lattices",
    "haf_features",
    "generate_pool",
    "fscore",
    "fscore_linear",
    "select_features",
    "default_features",
]

WINDOW = 14
LINEAR = 0
SYMMETRY = 1
_L = WINDOW + 1  # lattice edge


@dataclass(frozen=True, eq=False)
class FeatureSet:
    """A set of HAF features as arrays.

    Attributes
    ----------
    rects : (F, 4, 4) int16
        Per region ``(r0, r1, c0, c1)`` in window cells, half-open; unused regions are zero.
    weights : (F, 4) float64
        Region weights; 0 marks an unused region.
    kinds : (F,) int8
        ``LINEAR`` (weighted sum) or ``SYMMETRY`` (regions 0, 1, 2 = side, centre, side).
    meta : dict
        Provenance (how the set was generated or selected).
    """

    rects: np.ndarray
    weights: np.ndarray
    kinds: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rects = np.asarray(self.rects, dtype=np.int16)
        weights = np.asarray(self.weights, dtype=np.float64)
        kinds = np.asarray(self.kinds, dtype=np.int8).reshape(-1)
        f = len(kinds)
        if rects.shape != (f, 4, 4) or weights.shape != (f, 4):
            raise InvalidParameterError(
                f"rects must be (F, 4, 4) and weights (F, 4) for F = {f} kinds, got {rects.shape}, {weights.shape}"
            )
        used = weights != 0
        r0, r1, c0, c1 = (rects[..., k] for k in range(4))
        ok = (r0 >= 0) & (r1 <= WINDOW) & (r0 < r1) & (c0 >= 0) & (c1 <= WINDOW) & (c0 < c1)
        if not ok[used].all():
            raise InvalidParameterError(f"every used region must satisfy 0 <= r0 < r1 <= {WINDOW} and 0 <= c0 < c1 <= {WINDOW}")
        if not np.isin(kinds, (LINEAR, SYMMETRY)).all():
            raise InvalidParameterError("kinds must be 0 (linear) or 1 (symmetry)")
        if (used.sum(axis=1) < 2).any():
            raise InvalidParameterError("every feature needs 2 to 4 regions with non-zero weight")
        if (used[kinds == SYMMETRY, :3].sum(axis=1) != 3).any():
            raise InvalidParameterError("a symmetry feature needs exactly regions 0, 1, 2")
        object.__setattr__(self, "rects", np.where(used[..., None], rects, 0).astype(np.int16))
        object.__setattr__(self, "weights", weights)
        object.__setattr__(self, "kinds", kinds)

    def __len__(self) -> int:
        return len(self.kinds)

    @property
    def n_regions(self) -> np.ndarray:
        """(F,) number of regions of each feature (2-4)."""
        return (self.weights != 0).sum(axis=1)

    def subset(self, index: np.ndarray) -> "FeatureSet":
        """The features at ``index`` (in that order)."""
        idx = np.asarray(index)
        return FeatureSet(self.rects[idx], self.weights[idx], self.kinds[idx], dict(self.meta))

    # -- compiled corner-weight matrices ------------------------------------------
    @staticmethod
    def _corner_matrix(rects: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """``(225, n)`` matrix mapping a window's lattice to the weighted region sums.

        ``rects``/``weights`` are ``(n, k, 4)``/``(n, k)``; all regions of a column are summed.
        """
        n = rects.shape[0]
        r0, r1, c0, c1 = (rects[..., k].astype(np.intp) for k in range(4))
        idx = np.stack([r1 * _L + c1, r0 * _L + c1, r1 * _L + c0, r0 * _L + c0], axis=-1)  # (n, k, 4)
        sgn = np.array([1.0, -1.0, -1.0, 1.0])
        vals = weights[..., None] * sgn
        col = np.broadcast_to(np.arange(n)[:, None, None], idx.shape)
        out = np.zeros((_L * _L, n))
        np.add.at(out, (idx.ravel(), col.ravel()), vals.ravel())
        return out

    @cached_property
    def linear_index(self) -> np.ndarray:
        """Positions of the linear features."""
        return np.flatnonzero(self.kinds == LINEAR)

    @cached_property
    def symmetry_index(self) -> np.ndarray:
        """Positions of the symmetry features."""
        return np.flatnonzero(self.kinds == SYMMETRY)

    @cached_property
    def linear_matrix(self) -> np.ndarray:
        """``(225, F_lin)`` corner weights of the linear features."""
        i = self.linear_index
        return self._corner_matrix(self.rects[i], self.weights[i])

    @cached_property
    def symmetry_matrix(self) -> np.ndarray:
        """``(225, 3 F_sym)`` corner weights of the 3 weighted regions of each symmetry feature."""
        i = self.symmetry_index
        rects = self.rects[i, :3].reshape(-1, 1, 4)
        weights = self.weights[i, :3].reshape(-1, 1)
        return self._corner_matrix(rects, weights)

    @cached_property
    def _sparse(self) -> dict[Any, Any]:
        """Sparse corner weights, rows = [linear features; symmetry regions 0; 1; 2] (float64, float32).

        Every region contributes its 4 signed, weighted corners, so the sparse product costs a
        few percent of a dense one, and the blocks of its result are contiguous row slices.
        """
        from scipy import sparse

        sym = self.symmetry_matrix.reshape(_L * _L, -1, 3)
        C = np.concatenate([self.linear_matrix, sym[:, :, 0], sym[:, :, 1], sym[:, :, 2]], axis=1)
        return {np.float64: sparse.csr_matrix(C.T), np.float32: sparse.csr_matrix(C.T.astype(np.float32))}

    @cached_property
    def _order(self) -> np.ndarray | None:
        """Row permutation from [linear; symmetry] back to feature order (None if identity)."""
        pos = np.concatenate([self.linear_index, self.symmetry_index])
        inv = np.empty(len(pos), dtype=np.intp)
        inv[pos] = np.arange(len(pos))
        return None if (inv == np.arange(len(inv))).all() else inv

    def evaluate_t(self, lattices_t: np.ndarray, dtype: type = np.float64) -> np.ndarray:
        """Feature values ``(F, M)`` (feature-major) from lattices ``(225, M)``.

        One sparse product of the compiled corner weights (the 4 signed, weighted corners of every
        region) with the lattices gives all region sums; the symmetry features then take
        ``r_c - max(r_l, r_r)`` where positive, else -1.  ``dtype=np.float32`` is the run-time
        path; lattices should then be window-local (:func:`window_lattices` returns them so),
        which keeps the rounding error below 1e-5 m.
        """
        ft = np.float32 if dtype == np.float32 else np.float64
        lat = np.ascontiguousarray(lattices_t, dtype=ft)
        Ut = np.asarray(self._sparse[ft] @ lat)
        n_lin, n_sym = len(self.linear_index), len(self.symmetry_index)
        if n_sym:
            r0, r1, r2 = (Ut[n_lin + k * n_sym:n_lin + (k + 1) * n_sym] for k in range(3))
            np.maximum(r0, r2, out=r0)
            np.subtract(r1, r0, out=r0)  # r_c - max(r_l, r_r) = min(r_c - r_l, r_c - r_r)
            r0[r0 <= 0] = -1.0
            Ut = Ut[:n_lin + n_sym]  # [linear; symmetry] rows, a view
        order = self._order
        return Ut.take(order, axis=0) if order is not None else np.ascontiguousarray(Ut)

    def evaluate(self, lattices: np.ndarray, dtype: type = np.float64) -> np.ndarray:
        """Feature values ``(M, F)`` from window lattices ``(M, 225)`` (see :meth:`evaluate_t`)."""
        lat = np.asarray(lattices)
        return np.ascontiguousarray(self.evaluate_t(lat.T, dtype=dtype).T)

    # -- files ------------------------------------------------------------------------
    def save(self, path: str | Path, **meta: Any) -> None:
        """Write the set as ``.npz`` plain arrays (no pickle)."""
        import json

        from ..cloud.io import atomic_savez

        info = {**self.meta, **meta}
        atomic_savez(path, rects=self.rects, weights=self.weights, kinds=self.kinds,
                     meta_json=np.array(json.dumps(info, sort_keys=True)))

    @classmethod
    def load(cls, path: str | Path) -> "FeatureSet":
        """Read a set written by :meth:`save`."""
        import json

        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta_json"])) if "meta_json" in z else {}
                return cls(z["rects"], z["weights"], z["kinds"], meta)
        except (OSError, KeyError, ValueError) as exc:
            raise ModelFileError(f"cannot read HAF feature set {path}: {exc}") from None


def window_lattices(integral: np.ndarray, roll_index: np.ndarray, rows: np.ndarray,
                    cols: np.ndarray, window: int = WINDOW, dtype: type | None = None,
                    transposed: bool = False) -> np.ndarray:
    """Integral-image lattices of windows, gathered in one ``take``.

    Parameters
    ----------
    integral : (R, H + 1, W + 1) float
        Integral images of the rolled height grids.
    roll_index, rows, cols : (M,) int
        Roll and centre cell of each window; the window covers rows ``row - w/2 .. row + w/2 - 1``.
    dtype : numpy dtype, optional
        Cast the (window-local) result, e.g. to float32 for fast evaluation.
    transposed : bool
        Return ``((w + 1)^2, M)`` (lattice-major, what :meth:`FeatureSet.evaluate_t` takes).

    Returns
    -------
    (M, (w + 1)^2) float
        The ``(w + 1) x (w + 1)`` integral-image values on the window's cell corners,
        ``AH[roll, row - w/2 + p, col - w/2 + q]``, made window-local by subtracting the window's
        first lattice row and column (``L[p, q] - L[p, 0] - L[0, q] + L[0, 0]``).  Every region sum
        (4 look-ups, Eq. 3.5) is unchanged by that, and the values stay small (better rounding).
    """
    ii = np.asarray(integral)
    _, hp, wp = ii.shape
    half = window // 2
    r = np.asarray(roll_index, dtype=np.intp)
    a = np.asarray(rows, dtype=np.intp) - half
    b = np.asarray(cols, dtype=np.intp) - half
    if len(a) and (a.min() < 0 or b.min() < 0 or a.max() + window >= hp or b.max() + window >= wp):
        raise InvalidParameterError(f"window centres must keep a {half}-cell border inside the grid")
    base = (r * hp + a) * wp + b
    p = np.arange(window + 1)
    offs = (p[:, None] * wp + p[None, :]).ravel()
    if transposed:
        lat = ii.ravel().take(offs[:, None] + base[None, :]).reshape(window + 1, window + 1, -1)
        lat -= lat[:1]
        lat -= lat[:, :1]
        lat = lat.reshape(-1, len(base))
    else:
        lat = ii.ravel().take(base[:, None] + offs[None, :]).reshape(-1, window + 1, window + 1)
        lat -= lat[:, :1, :]
        lat -= lat[:, :, :1]
        lat = lat.reshape(len(base), -1)
    return lat if dtype is None else lat.astype(dtype)


def haf_features(integral: np.ndarray, roll_index: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                 features: FeatureSet, dtype: type = np.float64, transposed: bool = False) -> np.ndarray:
    """HAF vectors (thesis Eq. 3.3) of the given windows: ``(M, F)``, or ``(F, M)`` if ``transposed``."""
    lat = window_lattices(integral, roll_index, rows, cols, dtype=None if dtype == np.float64 else dtype,
                          transposed=True)
    Xt = features.evaluate_t(lat, dtype=dtype)
    return Xt if transposed else np.ascontiguousarray(Xt.T)


# ------------------------------------------------------------------------------------------
# Candidate pool
# ------------------------------------------------------------------------------------------
def _rand_range(rng: np.random.Generator, n: int, lo: int = 0, hi: int = WINDOW, min_len: int = 1,
                max_len: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random half-open ranges inside ``[lo, hi)``."""
    lo = np.broadcast_to(np.asarray(lo), (n,)).astype(int)
    hi = np.broadcast_to(np.asarray(hi), (n,)).astype(int)
    span = hi - lo
    mx = span if max_len is None else np.minimum(span, max_len)
    length = min_len + np.floor(rng.random(n) * (mx - min_len + 1)).astype(int)
    length = np.clip(length, min_len, np.maximum(mx, min_len))
    start = lo + np.floor(rng.random(n) * (span - length + 1)).astype(int)
    return start, start + length


def _rand_rect(rng: np.random.Generator, n: int, **kw: Any) -> np.ndarray:
    r0, r1 = _rand_range(rng, n, **kw)
    c0, c1 = _rand_range(rng, n, **kw)
    full = rng.random(n) < 0.25  # a quarter span all jaw columns (strips across the closing axis)
    c0 = np.where(full, 0, c0)
    c1 = np.where(full, WINDOW, c1)
    return np.stack([r0, r1, c0, c1], axis=-1)


def _area(rect: np.ndarray) -> np.ndarray:
    return ((rect[..., 1] - rect[..., 0]) * (rect[..., 3] - rect[..., 2])).astype(float)


def _disjoint(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[:, 1] <= b[:, 0]) | (b[:, 1] <= a[:, 0]) | (a[:, 3] <= b[:, 2]) | (b[:, 3] <= a[:, 2])


def generate_pool(n: int = 70000, rng: None | int | np.random.Generator = None) -> FeatureSet:
    """An automatically generated pool of HAF candidates (the paper generated about 70,000).

    Families (shares of ``n``):

    * 30 %: two overlapping regions, an inner rectangle inside an outer one (thesis Fig. 3.2,
      left): ``mean(inner) - beta * mean(outer minus inner)``;
    * 22 %: two disjoint regions: ``mean(A) - beta * mean(B)``;
    * 28 %: three disjoint strips across the closing axis (side, centre, side) with weights
      ``(-a, 1 + ..., -b)`` on their means (Fig. 3.2, middle);
    * 14 %: four regions with random signs (Fig. 3.2, right);
    * 6 %: symmetry features on side-centre-side strips (haf_grasping's last features).

    ``beta`` and the side weights are drawn from {0.5, 1, 2}.  Weights are set on region *sums*,
    scaled by the region areas so that each feature compares mean heights.

    Returns
    -------
    FeatureSet
        ``n`` distinct features.
    """
    from .._validate import as_rng

    g = as_rng(rng)
    if not 10 <= int(n) <= 1_000_000:
        raise InvalidParameterError(f"pool size must be in [10, 1e6], got {n}")
    n = int(n)
    rects, weights, kinds = _generate(int(1.5 * n) + 100, g)
    while True:  # a few rounds at most: top up until n distinct candidates exist
        key = np.concatenate([rects.reshape(len(rects), -1).astype(float), np.round(weights, 9),
                              kinds[:, None]], axis=1)
        _, first = np.unique(key, axis=0, return_index=True)
        if len(first) >= n:
            break
        more = _generate(n, g)
        rects, weights, kinds = (np.concatenate([a, b]) for a, b in zip((rects, weights, kinds), more))
    keep = np.sort(g.choice(np.sort(first), size=n, replace=False))
    return FeatureSet(rects[keep], weights[keep], kinds[keep],
                      {"generator": "graspkit.haf.features.generate_pool", "n": n})


def _generate(n: int, g: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """About ``n`` raw candidates (before de-duplication); see :func:`generate_pool`."""
    counts = np.floor(np.array([0.30, 0.22, 0.28, 0.14, 0.06]) * n).astype(int)
    counts[0] += n - counts.sum()
    betas = np.array([0.5, 1.0, 1.0, 2.0])
    rects_all, w_all, k_all = [], [], []

    # 1) inner inside outer
    m = counts[0]
    outer = _rand_rect(g, m, min_len=2)
    r0, r1 = _rand_range(g, m, outer[:, 0], outer[:, 1], 1)
    c0, c1 = _rand_range(g, m, outer[:, 2], outer[:, 3], 1)
    inner = np.stack([r0, r1, c0, c1], axis=-1)
    ai, ao = _area(inner), _area(outer)
    good = ao > ai
    outer, inner, ai, ao = outer[good], inner[good], ai[good], ao[good]
    beta = g.choice(betas, len(ai))
    rect = np.zeros((len(ai), 4, 4), int)
    rect[:, 0], rect[:, 1] = outer, inner
    w = np.zeros((len(ai), 4))
    w[:, 0] = -beta / (ao - ai)
    w[:, 1] = 1.0 / ai + beta / (ao - ai)
    rects_all.append(rect); w_all.append(w); k_all.append(np.zeros(len(ai), int))

    # 2) two disjoint regions
    m = counts[1]
    a, b = _rand_rect(g, m), _rand_rect(g, m)
    ok = _disjoint(a, b)
    a, b = a[ok], b[ok]
    beta = g.choice(betas, len(a))
    rect = np.zeros((len(a), 4, 4), int)
    rect[:, 0], rect[:, 1] = a, b
    w = np.zeros((len(a), 4))
    w[:, 0], w[:, 1] = 1.0 / _area(a), -beta / _area(b)
    rects_all.append(rect); w_all.append(w); k_all.append(np.zeros(len(a), int))

    # 3) + 5) three strips across the closing axis: side [s0, s1), centre [m0, m1), side [t0, t1)
    def strips(m: int) -> np.ndarray:
        cut = np.sort(np.floor(g.random((m, 2)) * (WINDOW - 1)).astype(int) + 1, axis=1)
        cut[:, 1] = np.maximum(cut[:, 1], cut[:, 0] + 1)
        ok = cut[:, 1] < WINDOW
        cut = cut[ok]
        m = len(cut)
        s0, s1 = _rand_range(g, m, 0, cut[:, 0], 1)
        m0, m1 = _rand_range(g, m, cut[:, 0], cut[:, 1], 1)
        t0, t1 = _rand_range(g, m, cut[:, 1], WINDOW, 1)
        cols = [_rand_range(g, m, 0, WINDOW, 1) for _ in range(3)]
        same = g.random(m) < 0.6  # often the three strips share their jaw extent
        for k in (1, 2):
            cols[k] = (np.where(same, cols[0][0], cols[k][0]), np.where(same, cols[0][1], cols[k][1]))
        rect = np.zeros((m, 4, 4), int)
        for k, (r_lo, r_hi) in enumerate(((s0, s1), (m0, m1), (t0, t1))):
            rect[:, k] = np.stack([r_lo, r_hi, cols[k][0], cols[k][1]], axis=-1)
        return rect

    rect = strips(counts[2])
    wa, wb = g.choice(betas, len(rect)), g.choice(betas, len(rect))
    w = np.zeros((len(rect), 4))
    w[:, 0] = -wa / _area(rect[:, 0])
    w[:, 1] = (wa + wb) / 2 / _area(rect[:, 1]) * g.choice([1.0, 2.0], len(rect))
    w[:, 2] = -wb / _area(rect[:, 2])
    rects_all.append(rect); w_all.append(w); k_all.append(np.zeros(len(rect), int))

    # 4) four regions, random signs (at least one of each)
    m = counts[3]
    rect = np.stack([_rand_rect(g, m) for _ in range(4)], axis=1)
    sgn = g.choice([-1.0, 1.0], (m, 4))
    sgn[:, 0], sgn[:, 1] = 1.0, -1.0
    w = sgn * g.choice(betas, (m, 4)) / _area(rect)
    rects_all.append(rect); w_all.append(w); k_all.append(np.zeros(m, int))

    rect = strips(counts[4])
    w = np.zeros((len(rect), 4))
    w[:, :3] = 1.0 / _area(rect[:, :3])
    rects_all.append(rect); w_all.append(w); k_all.append(np.full(len(rect), SYMMETRY))

    return np.concatenate(rects_all), np.concatenate(w_all), np.concatenate(k_all)


# ------------------------------------------------------------------------------------------
# F-score selection
# ------------------------------------------------------------------------------------------
def fscore(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """F-score of each column of ``X`` for binary labels ``y`` (Chen and Lin 2006).

    ``F = ((m+ - m)^2 + (m- - m)^2) / (s+^2 + s-^2)`` with class means ``m+-``, overall mean
    ``m`` and unbiased class variances ``s+-^2``.  Higher separates the classes better.
    """
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    if y.all() or not y.any():
        raise InvalidParameterError("fscore needs both positive and negative samples")
    m = X.mean(axis=0)
    mp, mn = X[y].mean(axis=0), X[~y].mean(axis=0)
    vp = X[y].var(axis=0, ddof=1) if y.sum() > 1 else np.zeros_like(m)
    vn = X[~y].var(axis=0, ddof=1) if (~y).sum() > 1 else np.zeros_like(m)
    return ((mp - m) ** 2 + (mn - m) ** 2) / np.maximum(vp + vn, 1e-300)


def fscore_linear(lattices: np.ndarray, y: np.ndarray, corner_matrix: np.ndarray,
                  chunk: int = 8192) -> np.ndarray:
    """F-scores of linear features from class means and covariances of the lattices.

    A linear feature is ``f = L . c`` for its corner column ``c``, so its class means and
    variances are ``mu . c`` and ``c^T S c``: the F-scores of a 70,000-feature pool need two
    ``225 x 225`` covariances instead of 70,000 feature columns.
    """
    L = np.asarray(lattices, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    if y.all() or not y.any() or y.sum() < 2 or (~y).sum() < 2:
        raise InvalidParameterError("fscore_linear needs at least 2 positive and 2 negative samples")
    mu = L.mean(axis=0)
    out = np.empty(corner_matrix.shape[1])
    stats = []
    for mask in (y, ~y):
        Z = L[mask]
        m = Z.mean(axis=0)
        S = np.cov(Z, rowvar=False, ddof=1)
        stats.append((m, S))
    for s in range(0, corner_matrix.shape[1], chunk):
        C = corner_matrix[:, s:s + chunk]
        num = ((stats[0][0] - mu) @ C) ** 2 + ((stats[1][0] - mu) @ C) ** 2
        den = np.einsum("ij,ij->j", C, stats[0][1] @ C) + np.einsum("ij,ij->j", C, stats[1][1] @ C)
        out[s:s + chunk] = num / np.maximum(den, 1e-300)
    return out


def select_features(
    pool: FeatureSet,
    lattices: list[np.ndarray] | np.ndarray,
    labels: list[np.ndarray] | np.ndarray,
    n_select: int = 300,
    *,
    max_corr: float = 0.97,
    n_shortlist: int = 4000,
    n_corr_samples: int = 4000,
    rng: None | int | np.random.Generator = None,
) -> tuple[FeatureSet, np.ndarray]:
    """Select ``n_select`` features of ``pool`` by F-score, skipping near-duplicates.

    Parameters
    ----------
    pool : FeatureSet
        Candidates.
    lattices, labels : (M, 225) float and (M,) bool, or lists of them (one per task, e.g. per
        gripper)
        Labelled training windows.  With several tasks the ranking interleaves the tasks' own
        F-score rankings, so each task keeps its best features.
    max_corr : float
        A candidate whose absolute correlation with an already selected feature exceeds this is
        skipped (F-score alone would pick many shifted copies of one rectangle pair).

    Returns
    -------
    FeatureSet, (n_select,) float
        The selected features (best first) and their F-scores (the best over tasks).
    """
    from .._validate import as_rng

    g = as_rng(rng)
    if isinstance(lattices, np.ndarray):
        lattices, labels = [lattices], [labels]
    n_pool = len(pool)
    scores = np.zeros((len(lattices), n_pool))
    for t, (L, y) in enumerate(zip(lattices, labels)):
        y = np.asarray(y, dtype=bool)
        scores[t, pool.linear_index] = fscore_linear(L, y, pool.linear_matrix)
        if len(pool.symmetry_index):
            sym = pool.subset(pool.symmetry_index)
            scores[t, pool.symmetry_index] = fscore(sym.evaluate(L), y)
    scores = np.nan_to_num(scores, nan=0.0)
    # interleave the per-task rankings into one order
    ranks = np.argsort(-scores, axis=1, kind="stable")
    order = ranks.T.ravel()
    _, first = np.unique(order, return_index=True)
    order = order[np.sort(first)][: min(n_shortlist, n_pool)]
    best = scores.max(axis=0)
    # near-duplicate filter on explicit values of the shortlist
    L_all = np.concatenate([np.asarray(L, dtype=np.float64) for L in lattices])
    take = g.choice(len(L_all), size=min(n_corr_samples, len(L_all)), replace=False)
    V = pool.subset(order).evaluate(L_all[take])
    V = V - V.mean(axis=0)
    norm = np.linalg.norm(V, axis=0)
    V = V / np.where(norm > 0, norm, 1.0)
    chosen: list[int] = []
    for k in range(len(order)):  # greedy over the shortlist (training only, not a hot path)
        if norm[k] == 0:
            continue
        if chosen and np.abs(V[:, chosen].T @ V[:, k]).max() > max_corr:
            continue
        chosen.append(k)
        if len(chosen) >= n_select:
            break
    idx = order[np.asarray(chosen, dtype=int)]
    sel = pool.subset(idx)
    sel = FeatureSet(sel.rects, sel.weights, sel.kinds,
                     {**pool.meta, "selected": int(len(idx)), "pool_size": n_pool, "max_corr": max_corr,
                      "selection": "F-score (Chen and Lin 2006), interleaved over tasks, near-duplicates skipped"})
    return sel, best[idx]


_DEFAULT: dict[str, FeatureSet] = {}


def default_features() -> FeatureSet:
    """The shipped selected feature set ``graspkit/data/haf_features.npz`` (cached)."""
    from .._threads import LOAD_LOCK

    with LOAD_LOCK:  # one load even when several threads ask at once
        if "set" not in _DEFAULT:
            path = resources.files("graspkit") / "data" / "haf_features.npz"
            with resources.as_file(path) as p:
                if not Path(p).is_file():
                    raise ModelFileError(f"the HAF feature set {p} is missing; run `graspkit train haf`")
                _DEFAULT["set"] = FeatureSet.load(p)
    return _DEFAULT["set"]
