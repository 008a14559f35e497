"""Calibration of the planners' ``p_success``: the predicted chance against the simulated outcome.

A planner's ``meta["p_success"]`` claims the chance that a grasp holds when the arm executes it
with its error.  Here that claim meets the simulator: every executed grasp of the isolated trials
(:func:`graspkit.evaluate.isolated_trials`) records the ``p_success`` of the grasp it executed
and whether the perturbed execution lifted the item.

* :func:`reliability`: the reliability diagram (10 equal-width bins of the prediction, the
  observed success frequency per bin, with counts), the Brier score and the expected calibration
  error.
* :func:`calibration_pairs`: ``(p_success, outcome)`` of the executed attempts of trial results.
* :func:`run_calibration`: the trials of several strategies, pooled.
* :func:`write_calibration`: ``calibration.png``, ``calibration.md`` and ``calibration.json``.

Definitions (``N`` executed grasps with prediction ``p_i`` and outcome ``y_i`` in {0, 1}):

* Brier score: ``mean((p_i - y_i)^2)``; 0 is perfect, and always predicting the base rate ``b``
  scores ``b (1 - b)``.
* Bins: ``[0, 0.1), [0.1, 0.2), ..., [0.9, 1.0]`` (the last one closed).
* ECE: ``sum_b (n_b / N) |mean(p in b) - mean(y in b)|``, weighted by the bin counts ``n_b``.

References
----------
Guo et al., "On calibration of modern neural networks", ICML 2017 (ECE, reliability diagrams);
Brier, "Verification of forecasts expressed in terms of probability", 1950.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["Reliability", "reliability", "calibration_pairs", "CalibrationRun", "run_calibration",
           "write_calibration", "plot_reliability", "CALIBRATION_STRATEGIES"]

#: Every planner with its gripper(s): (planner, gripper).
CALIBRATION_STRATEGIES: tuple[tuple[str, str], ...] = (
    ("cna", "vacuum"), ("cna", "pincher"), ("haf", "pincher"), ("agile", "pincher"), ("centroid", "vacuum"))


@dataclass(frozen=True)
class Reliability:
    """A reliability diagram with its scores.

    Attributes
    ----------
    edges : (B + 1,) float
        Bin edges of the predicted probability (10 equal-width bins by default).
    counts : (B,) int
        Executed grasps per bin.
    mean_predicted : (B,) float
        Mean prediction per bin (NaN for an empty bin).
    observed : (B,) float
        Observed success frequency per bin (NaN for an empty bin).
    brier : float
        Mean squared error of the predictions.
    ece : float
        Expected calibration error, weighted by the bin counts.
    n : int
        Executed grasps with a prediction.
    base_rate : float
        Observed success frequency over all of them.
    """

    edges: np.ndarray
    counts: np.ndarray
    mean_predicted: np.ndarray
    observed: np.ndarray
    brier: float
    ece: float
    n: int
    base_rate: float

    @property
    def brier_base_rate(self) -> float:
        """Brier score of always predicting the base rate, ``b (1 - b)``."""
        return self.base_rate * (1.0 - self.base_rate)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN -> None)."""
        def fl(a: np.ndarray) -> list[float | None]:
            return [None if not np.isfinite(v) else round(float(v), 6) for v in a]

        return {"n": self.n, "brier": _r(self.brier), "ece": _r(self.ece), "base_rate": _r(self.base_rate),
                "brier_base_rate": _r(self.brier_base_rate), "edges": fl(self.edges),
                "counts": [int(c) for c in self.counts], "mean_predicted": fl(self.mean_predicted),
                "observed": fl(self.observed)}


def _r(v: float) -> float | None:
    return None if not np.isfinite(v) else round(float(v), 6)


def reliability(predicted: Any, outcome: Any, *, bins: int = 10) -> Reliability:
    """Reliability diagram, Brier score and expected calibration error.

    Parameters
    ----------
    predicted : (N,) float
        Predicted success probabilities in [0, 1].
    outcome : (N,) bool or {0, 1}
        Observed outcomes.
    bins : int
        Equal-width bins over [0, 1] (default 10); the last bin includes 1.

    Returns
    -------
    Reliability
        With ``n = 0``, NaN scores and empty bins when ``predicted`` is empty.

    Raises
    ------
    InvalidParameterError
        For mismatched lengths, a prediction outside [0, 1] or NaN, an outcome other than 0/1, or
        ``bins < 1``.
    """
    p = np.asarray(predicted, dtype=np.float64).reshape(-1)
    y_raw = np.asarray(outcome).reshape(-1)
    if p.shape != y_raw.shape:
        raise InvalidParameterError(f"predicted has {p.size} values but outcome has {y_raw.size}")
    if not isinstance(bins, (int, np.integer)) or bins < 1:
        raise InvalidParameterError(f"bins must be a positive integer, got {bins!r}")
    if p.size and (not np.isfinite(p).all() or p.min() < 0.0 or p.max() > 1.0):
        bad = p[~(np.isfinite(p) & (p >= 0.0) & (p <= 1.0))][0]
        raise InvalidParameterError(f"predicted probabilities must lie in [0, 1], got {bad}")
    y = y_raw.astype(np.float64)
    if y.size and not np.isin(y, (0.0, 1.0)).all():
        raise InvalidParameterError(f"outcome must be 0/1 or bool, got {y_raw[~np.isin(y, (0.0, 1.0))][0]!r}")
    edges = np.linspace(0.0, 1.0, int(bins) + 1)
    idx = np.clip(np.floor(p * bins).astype(np.intp), 0, bins - 1)
    counts = np.bincount(idx, minlength=bins)
    sum_p = np.bincount(idx, weights=p, minlength=bins)
    sum_y = np.bincount(idx, weights=y, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_p = np.where(counts > 0, sum_p / counts, np.nan)
        freq = np.where(counts > 0, sum_y / counts, np.nan)
    n = int(p.size)
    if n == 0:
        return Reliability(edges, counts, mean_p, freq, float("nan"), float("nan"), 0, float("nan"))
    ece = float(np.sum(np.abs(sum_p - sum_y)) / n)  # sum_b n_b/N |mean_p_b - freq_b|
    brier = float(np.mean((p - y) ** 2))
    return Reliability(edges, counts, mean_p, freq, brier, ece, n, float(y.mean()))


def calibration_pairs(results: Iterable[Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(p_success, success, strategy label)`` of every executed attempt that has a prediction.

    Parameters
    ----------
    results : iterable of TrialResults

    Returns
    -------
    p : (N,) float
    y : (N,) bool
    label : (N,) str
    """
    p: list[float] = []
    y: list[bool] = []
    lab: list[str] = []
    for tr in results:
        for r in tr.records:
            if r.executed_pose is not None and np.isfinite(r.p_success):
                p.append(float(r.p_success))
                y.append(bool(r.success))
                lab.append(tr.label)
    return np.asarray(p, dtype=np.float64), np.asarray(y, dtype=bool), np.asarray(lab, dtype=str)


@dataclass
class CalibrationRun:
    """Trials of several strategies and their pooled calibration.

    Attributes
    ----------
    results : list of TrialResults
    config : dict
        How the run was made (items, attempts, seed, imprecision, bins, obstacles).
    """

    results: list[Any] = field(default_factory=list)
    config: dict[str, Any] = field(default_factory=dict)

    def summary(self, bins: int = 10) -> dict[str, Any]:
        """Pooled and per-strategy :class:`Reliability` (as dicts) and attempt counts."""
        p, y, lab = calibration_pairs(self.results)
        per: dict[str, Any] = {}
        for tr in self.results:
            m = lab == tr.label
            executed = sum(r.executed_pose is not None for r in tr.records)
            per[tr.label] = dict(reliability(p[m], y[m], bins=bins).to_dict(), attempts=len(tr.records),
                                 executed=executed, success=_r(float(np.mean([r.success for r in tr.records]))
                                                              if tr.records else float("nan")))
        recs = [r for tr in self.results for r in tr.records]
        pooled = dict(reliability(p, y, bins=bins).to_dict(), attempts=len(recs),
                      executed=sum(r.executed_pose is not None for r in recs),
                      success=_r(float(np.mean([r.success for r in recs])) if recs else float("nan")))
        return {"pooled": pooled, "strategies": per, "config": self.config}


def run_calibration(strategies: Sequence[tuple[str, str]] = CALIBRATION_STRATEGIES, items: Any = "all",
                    attempts: int = 10, *, rng: int = 0, noise: Any = None, obstacles: bool = True,
                    progress: bool | None = None, workers: int = 1, scheduler: Any = None) -> CalibrationRun:
    """The isolated trials of every strategy on the same scenes, for calibration.

    Parameters
    ----------
    strategies : sequence of (planner, gripper)
        Default :data:`CALIBRATION_STRATEGIES` (every planner).
    items : "all", "compatible" or names
        As :func:`graspkit.evaluate.isolated_trials`; every strategy runs on every item.
    attempts : int
        Attempts per item and strategy.
    rng : int
        Seed (the same scenes for every strategy).
    noise : ImprecisionParams, optional
        Executed error; default 1 cm / 2 deg (mean), the error the planners' ``p_success``
        assumes by default.
    obstacles : bool
        Pass the rest of the frame as ``obstacles=``.
    progress : bool, optional
    workers, scheduler
        As :func:`graspkit.evaluate.isolated_trials` (the records do not depend on them).

    Returns
    -------
    CalibrationRun
        No robot reachability filter: the executed grasp is the planner's first.
    """
    from dataclasses import asdict

    from .trials import ImprecisionParams, isolated_trials

    noise = noise if noise is not None else ImprecisionParams(position_error_m=0.01, angle_error_deg=2.0)
    run = CalibrationRun(config={"items": items if isinstance(items, str) else list(items), "attempts": int(attempts),
                                 "seed": int(rng), "imprecision": asdict(noise), "obstacles": bool(obstacles),
                                 "strategies": [f"{a}+{b}" for a, b in strategies], "robot": False})
    for planner, gripper in strategies:
        run.results.append(isolated_trials(planner, items, gripper, attempts, rng=rng, noise=noise,
                                           obstacles=obstacles, progress=progress, workers=workers,
                                           scheduler=scheduler))
    return run


def plot_reliability(diagrams: Mapping[str, Reliability], path: str | Path, *, title: str = "") -> Path:
    """Reliability diagram: observed success frequency against the mean prediction per bin.

    The first entry of ``diagrams`` is drawn as bars with the bin counts above them (the pooled
    diagram), the others as lines with markers.  The diagonal is perfect calibration.
    """
    from .reports import _pyplot

    plt = _pyplot()
    fig, (ax, axn) = plt.subplots(2, 1, figsize=(9.5, 7.0), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--", label="perfect calibration")
    for k, (name, rel) in enumerate(diagrams.items()):
        ok = rel.counts > 0
        if k == 0:
            centres = 0.5 * (rel.edges[:-1] + rel.edges[1:])
            width = np.diff(rel.edges)
            ax.bar(centres[ok], rel.observed[ok], width=width[ok] * 0.9, color="#1f77b4", alpha=0.35,
                   edgecolor="#1f77b4", label=f"{name}: observed per bin (ECE {rel.ece:.3f}, Brier {rel.brier:.3f})")
            lo, hi = _wilson(rel.observed[ok], rel.counts[ok])
            ax.errorbar(rel.mean_predicted[ok], rel.observed[ok],
                        yerr=[rel.observed[ok] - lo, hi - rel.observed[ok]], fmt="o-", color="#1f77b4", lw=1.5,
                        capsize=3, label="mean prediction vs observed, 95% Wilson interval")
            axn.bar(centres, rel.counts, width=width * 0.9, color="#1f77b4", alpha=0.6)
            for c, n in zip(centres, rel.counts):
                axn.text(c, n, str(int(n)), ha="center", va="bottom", fontsize=7)
        else:
            ax.plot(rel.mean_predicted[ok], rel.observed[ok], ".-", lw=1, alpha=0.8, color=f"C{k}",
                    label=f"{name} (n {rel.n}, ECE {rel.ece:.3f})")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_ylabel("observed success frequency")
    ax.set_title(title or "Predicted p_success vs simulated outcome")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    axn.set_xlabel("predicted p_success (10 equal-width bins)")
    axn.set_ylabel("grasps")
    axn.set_yscale("symlog", linthresh=10)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def _wilson(freq: np.ndarray, n: np.ndarray, z: float = 1.96) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of binomial frequencies ``freq`` over ``n`` trials (``n > 0``)."""
    n = np.asarray(n, dtype=np.float64)
    den = 1.0 + z * z / n
    mid = (freq + z * z / (2 * n)) / den
    half = z * np.sqrt(freq * (1 - freq) / n + z * z / (4 * n * n)) / den
    return np.clip(mid - half, 0.0, 1.0), np.clip(mid + half, 0.0, 1.0)


def _markdown(summary: Mapping[str, Any], command: str) -> str:
    pooled = summary["pooled"]
    cfg = summary["config"]
    imp = cfg.get("imprecision", {})
    lines = ["# Calibration of p_success in graspkit's simulator", "",
             f"Generated by `{command}`.", "",
             f"Seed {cfg.get('seed')}, {cfg.get('attempts')} attempts per item and strategy, items {cfg.get('items')}; "
             f"executed error {100 * imp.get('position_error_m', float('nan')):.1f} cm / "
             f"{imp.get('angle_error_deg', float('nan')):.1f} deg (mean); obstacles "
             f"{'on' if cfg.get('obstacles') else 'off'}; no reachability filter (the executed grasp is the "
             "planner's first).", "",
             "Bins: 10 equal-width bins of the predicted p_success, [0, 0.1), ..., [0.9, 1.0]. "
             "ECE = sum over bins of (n_bin / N) |mean prediction - observed frequency|. "
             "Brier = mean (p - outcome)^2; the reference 'base rate' Brier is that of always predicting "
             "the observed success rate.", "",
             "Success is over all attempts; the scores are over the executed grasps with a p_success.", "",
             "| strategy | attempts | executed with p_success | success | mean p_success | Brier | base-rate Brier | ECE |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]

    def f(v: Any, d: int = 3) -> str:
        return "" if v is None else f"{v:.{d}f}"

    for lab, s in list(summary["strategies"].items()) + [("all (pooled)", pooled)]:
        mp = None
        if s["n"]:
            cnt = np.asarray(s["counts"], dtype=float)
            mpred = np.asarray([np.nan if v is None else v for v in s["mean_predicted"]], dtype=float)
            mp = float(np.nansum(cnt * mpred) / cnt.sum())
        lines.append(f"| {lab} | {s.get('attempts', '')} | {s['n']} | {f(s.get('success'))} | "
                     f"{f(mp)} | {f(s['brier'])} | {f(s['brier_base_rate'])} | {f(s['ece'])} |")
    lines += ["", "Pooled reliability diagram:", "", "| bin | grasps | mean p_success | observed frequency |",
              "|---|---:|---:|---:|"]
    e = pooled["edges"]
    for k, n in enumerate(pooled["counts"]):
        lines.append(f"| [{e[k]:.1f}, {e[k + 1]:.1f}{']' if k == len(pooled['counts']) - 1 else ')'} | {n} | "
                     f"{f(pooled['mean_predicted'][k])} | {f(pooled['observed'][k])} |")
    lines += ["", "![reliability diagram](calibration.png)", ""]
    return "\n".join(lines)


def write_calibration(run: CalibrationRun, out_dir: str | Path, *, command: str = "graspkit evaluate --calibration",
                      figure: bool = True, bins: int = 10) -> dict[str, Path]:
    """Write ``calibration.png``, ``calibration.md`` and ``calibration.json`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    s = run.summary(bins=bins)
    paths = {"md": out / "calibration.md", "json": out / "calibration.json"}
    paths["md"].write_text(_markdown(s, command))
    p, y, lab = calibration_pairs(run.results)
    doc = dict(s, pairs=[{"strategy": str(a), "p_success": round(float(b), 6), "success": bool(c)}
                         for a, b, c in zip(lab, p, y)])
    paths["json"].write_text(json.dumps(doc, indent=1) + "\n")
    if figure:
        diagrams = {"all strategies": reliability(p, y, bins=bins)}
        for tr in run.results:
            m = lab == tr.label
            if m.any():
                diagrams[tr.label] = reliability(p[m], y[m], bins=bins)
        paths["png"] = plot_reliability(diagrams, out / "calibration.png")
    return paths
