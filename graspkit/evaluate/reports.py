"""Reports of trial results: markdown tables, JSON, and figures in the style of thesis Figs 4.4-4.8.

* Fig 4.4 style: number of items per strategy (bar chart).
* Fig 4.5 style: average success per strategy (bars, with the thesis's value beside when known).
* Figs 4.6-4.8 style: failure reasons per strategy (pie charts).
* Tables 4.3-4.5 style: success % per item, beside the thesis's number when the thesis tested it
  (:mod:`.markdown`).

matplotlib is imported only inside the figure functions (Agg backend, no display needed).

References
----------
Thesis Tables 4.3-4.5 and Figures 4.4-4.8.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import reasons as R
from .markdown import THESIS_AVERAGE, THESIS_SUCCESS, results_markdown
from .trials import TrialResults

__all__ = ["THESIS_SUCCESS", "THESIS_AVERAGE", "results_markdown", "write_report", "plot_success_per_strategy",
           "plot_items_per_strategy", "plot_failure_reasons", "plot_success_per_item", "load_results"]

_COLORS = {
    R.GRASP_NOT_FOUND: "#7f7f7f", R.NOT_FEASIBLE: "#1f77b4", R.IMPRECISION: "#ff7f0e", R.SLIP: "#d62728",
    R.TEXTURE: "#9467bd", R.NOT_REACHABLE: "#2ca02c",
}


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_success_per_strategy(results: Sequence[TrialResults], path: str | Path, *, thesis: bool = True) -> Path:
    """Bar chart of the average success per strategy (thesis Figure 4.5 style)."""
    plt = _pyplot()
    labels = [r.label for r in results]
    sim = [r.average for r in results]
    ref = [THESIS_AVERAGE.get(lab, np.nan) if thesis else np.nan for lab in labels]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(max(4.5, 1.8 * len(labels) + 2), 3.8))
    has_ref = np.isfinite(ref).any()
    w = 0.38 if has_ref else 0.6
    bars = ax.bar(x - (w / 2 if has_ref else 0), sim, w, label="simulation", color="#1f77b4")
    ax.bar_label(bars, fmt="%.0f%%", fontsize=8)
    if has_ref:
        rb = ax.bar(x + w / 2, np.nan_to_num(ref), w, label="thesis (real Baxter)", color="#bbbbbb", hatch="//")
        ax.bar_label(rb, labels=[f"{v:.0f}%" if np.isfinite(v) else "" for v in ref], fontsize=8)
    ax.set_xticks(x, labels, fontsize=9)
    ax.set_ylim(0, 110)
    ax.set_ylabel("average success (%)")
    ax.set_title("Percent success per grasping strategy")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_items_per_strategy(results: Sequence[TrialResults], path: str | Path) -> Path:
    """Bar chart of the number of items per strategy (thesis Figure 4.4 style)."""
    plt = _pyplot()
    labels = [r.label for r in results]
    n = [len(r.items) for r in results]
    fig, ax = plt.subplots(figsize=(max(4.5, 1.6 * len(labels) + 2), 3.5))
    bars = ax.bar(labels, n, color="#2ca02c", width=0.6)
    ax.bar_label(bars, fontsize=8)
    ax.set_ylabel("items")
    ax.set_title("Number of items per grasping strategy")
    ax.set_ylim(0, max(n + [1]) * 1.2)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_failure_reasons(res: TrialResults, path: str | Path) -> Path:
    """Pie chart of the failure reasons of one strategy (thesis Figures 4.6-4.8 style)."""
    plt = _pyplot()
    counts = {k: v for k, v in res.reason_counts().items() if v > 0}
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    if counts:
        total = sum(counts.values())
        wedges, _, _ = ax.pie(list(counts.values()), colors=[_COLORS.get(k, "#cccccc") for k in counts],
                              autopct=lambda p: f"{p:.0f}%" if p >= 4 else "", startangle=90, counterclock=False,
                              wedgeprops={"edgecolor": "white"}, textprops={"fontsize": 9})
        ax.legend(wedges, [f"{k} ({v})" for k, v in counts.items()], loc="center left", bbox_to_anchor=(1.0, 0.5),
                  fontsize=8, frameon=False)
        ax.set_title(f"Reasons for failure of {res.label} ({total} of {len(res.records)} attempts)", fontsize=10)
    else:
        ax.text(0.5, 0.5, "no failures", ha="center", va="center", fontsize=12)
        ax.set_axis_off()
        ax.set_title(f"Reasons for failure of {res.label}", fontsize=10)
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_success_per_item(res: TrialResults, path: str | Path, *, thesis: bool = True) -> Path:
    """Horizontal bars of success % per item, thesis values as markers (Tables 4.3-4.5 as a figure)."""
    plt = _pyplot()
    per_item = res.per_item()
    names = list(per_item)
    vals = [per_item[n] for n in names]
    ref_items = THESIS_SUCCESS.get(res.label, {}) if thesis else {}
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(6.4, 0.24 * len(names) + 1.3))
    bars = ax.barh(y, vals, color="#1f77b4", height=0.7, label="simulation")
    ax.bar_label(bars, fmt="%.0f", fontsize=6, padding=2)
    ry = [i for i, n in enumerate(names) if n in ref_items]
    if ry:
        ax.plot([ref_items[names[i]] for i in ry], ry, "k|", markersize=9, mew=2, label="thesis")
    ax.set_yticks(y, names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 112)
    ax.set_xlabel("success (%)")
    ax.set_title(f"{res.label}: success per item ({res.attempts} attempts), average {res.average:.1f}%", fontsize=9,
                 loc="left", pad=20)
    ax.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def write_report(results: TrialResults | Sequence[TrialResults], out_dir: str | Path, *, figures: bool = True,
                 thesis: bool = True) -> dict[str, Path]:
    """Write ``results.md``, ``results.json`` and the figures into ``out_dir``.

    Parameters
    ----------
    results : TrialResults or a sequence of them
        One per strategy.
    out_dir : path
        Created if missing.
    figures : bool
        Also write the PNG figures.
    thesis : bool
        Compare with the thesis's numbers where they exist.

    Returns
    -------
    dict of str to Path
        ``"markdown"``, ``"json"`` and one entry per figure.
    """
    res_list = [results] if isinstance(results, TrialResults) else list(results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    from ..cloud.io import atomic_write_bytes

    md = out / "results.md"
    atomic_write_bytes(md, ("# Simulated isolated-item trials\n\n" + results_markdown(res_list, thesis=thesis)).encode())
    paths["markdown"] = md
    js = out / "results.json"
    atomic_write_bytes(js, json.dumps({"strategies": [r.to_dict() for r in res_list]}, indent=1).encode())
    paths["json"] = js
    if figures:
        paths["success_per_strategy"] = plot_success_per_strategy(res_list, out / "success_per_strategy.png",
                                                                  thesis=thesis)
        paths["items_per_strategy"] = plot_items_per_strategy(res_list, out / "items_per_strategy.png")
        for r in res_list:
            s = _slug(r.label)
            paths[f"failures_{s}"] = plot_failure_reasons(r, out / f"failures_{s}.png")
            paths[f"success_per_item_{s}"] = plot_success_per_item(r, out / f"success_per_item_{s}.png", thesis=thesis)
    return paths


def load_results(path: str | Path) -> list[TrialResults]:
    """Read the ``results.json`` that :func:`write_report` wrote."""
    d = json.loads(Path(path).read_text())
    return [TrialResults.from_dict(s) for s in d["strategies"]]
