"""Figures of the chapter 4 reproduction that :mod:`graspkit.evaluate.reports` does not draw.

* Figure 4.2: the planning-time distribution per planner, measured (box plot with the points).
* The combined scheme: first-try and two-try success per item.
* The Table 4.1 oracle: fraction of successful candidate poses per item and gripper.

matplotlib is imported inside the functions only (Agg backend).

References
----------
Thesis Figure 4.2, Table 4.1 and section 5.2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["plot_planning_times", "plot_combined", "plot_oracle"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_planning_times(times: Mapping[str, Sequence[float]], path: str | Path, *,
                        thesis_max_s: Mapping[str, float] | None = None) -> Path:
    """Box plot (with jittered points) of the planning time per planner (thesis Figure 4.2).

    Parameters
    ----------
    times : dict
        ``{planner label: planning times in seconds}``; empty lists are drawn as "unavailable".
    path : path
        PNG output.
    thesis_max_s : dict, optional
        The thesis's maxima per label (section 5.1: AGILE up to 14 s, HAF 11 s, CNA 2 s), drawn as markers.
    """
    plt = _pyplot()
    labels = list(times)
    data = [np.asarray(times[k], dtype=float) for k in labels]
    fig, ax = plt.subplots(figsize=(max(5.0, 1.4 * len(labels) + 2), 4.6))
    pos = np.arange(1, len(labels) + 1)
    present = [i for i, d in enumerate(data) if d.size]
    if present:
        ax.boxplot([data[i] for i in present], positions=pos[present], widths=0.5, showfliers=False)
    rng = np.random.default_rng(0)
    for i in present:
        ax.plot(pos[i] + rng.uniform(-0.15, 0.15, data[i].size), data[i], ".", alpha=0.35, ms=3, color="#1f77b4")
    for i, d in enumerate(data):
        if not d.size:
            ax.text(pos[i], 0.5, "unavailable", ha="center", va="bottom", rotation=90, fontsize=8, color="#777777",
                    transform=ax.get_xaxis_transform())
    if thesis_max_s:
        xs = [pos[i] for i, k in enumerate(labels) if k in thesis_max_s]
        ys = [thesis_max_s[k] for k in labels if k in thesis_max_s]
        if xs:
            ax.plot(xs, ys, "r_", ms=18, mew=2, label="thesis maximum (real system)")
    ax.plot([], [], ".", color="#1f77b4", ms=6, label="one call (measured)")
    ax.plot([], [], "-", color="#ff7f0e", label="median (box: quartiles, whiskers: 1.5 IQR)")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, frameon=False)
    ax.set_yscale("log")
    ax.set_xticks(pos, labels, fontsize=9)
    ax.set_xlabel("planner (gripper)")
    ax.set_ylabel("planning time per call (s, log scale)")
    ax.set_title("Time each planner takes to compute a set of grasps (measured)", fontsize=10)
    ax.grid(axis="y", alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_combined(rows: Mapping[str, Mapping[str, Any]], path: str | Path) -> Path:
    """Horizontal bars per item: first-try success and success within two tries (the combined scheme)."""
    plt = _pyplot()
    names = list(rows)
    first = np.array([rows[n]["first"] for n in names], dtype=float)
    comb = np.array([rows[n]["combined"] for n in names], dtype=float)
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(6.8, 0.22 * len(names) + 1.5))
    ax.barh(y, comb, height=0.75, color="#2ca02c", label="within two tries (Table 4.7 order)")
    ax.barh(y, first, height=0.4, color="#1f77b4", label="first try")
    ax.set_yticks(y, names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 105)
    ax.set_xlabel("success (% of attempts)")
    ax.set_ylabel("item")
    mean = float(np.mean(comb)) if len(comb) else float("nan")
    # Legend above the bars, title above the legend: neither covers the data or the other.
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    ax.set_title(f"Combined scheme: {mean:.1f}% of attempts pick the item", fontsize=9, pad=20)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_oracle(oracle: Mapping[str, Mapping[str, Mapping[str, Any]]], thesis: Mapping[str, Any],
                path: str | Path) -> Path:
    """Per item and gripper: share of successful oracle poses; the thesis's Table 4.1 marks as dots."""
    plt = _pyplot()
    names = list(oracle)
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(6.8, 0.22 * len(names) + 1.5))
    for off, g, color in ((-0.2, "pincher", "#ff7f0e"), (0.2, "vacuum", "#1f77b4")):
        vals = [100 * oracle[n].get(g, {}).get("success_fraction", 0.0) for n in names]
        ax.barh(y + off, vals, height=0.38, color=color, label=f"{g}: successful poses %")
        marked = [i for i, n in enumerate(names) if n in thesis.get(g, ())]
        ax.plot([-2] * len(marked), y[marked] + off, "o", ms=3, color=color,
                label=f"{g}: thesis Table 4.1 marks it graspable")
    ax.set_yticks(y, names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(-4, 100)
    ax.set_xlabel("share of candidate poses that lift the item (%)")
    ax.set_ylabel("item")
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    ax.set_title("Table 4.1 oracle: outcome model over sampled poses", fontsize=9, pad=34)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
