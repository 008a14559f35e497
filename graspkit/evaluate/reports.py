"""Reports of trial results: markdown tables, JSON, and figures in the style of thesis Figs 4.4-4.8.

* Fig 4.4 style: number of items per strategy (bar chart).
* Fig 4.5 style: average success per strategy (bars, with the thesis's value beside when known).
* Figs 4.6-4.8 style: failure reasons per strategy (pie charts).
* Tables 4.3-4.5 style: success % per item, beside the thesis's number when the thesis tested it.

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
from .trials import TrialResults

__all__ = ["THESIS_SUCCESS", "THESIS_AVERAGE", "results_markdown", "write_report", "plot_success_per_strategy",
           "plot_items_per_strategy", "plot_failure_reasons", "plot_success_per_item", "load_results"]

#: Thesis Tables 4.3-4.5: success % per item on the real Baxter, 10 attempts each.
THESIS_SUCCESS: dict[str, dict[str, float]] = {
    "CNA with vacuum": {
        "colgate_toothbrush_4pk": 60, "composition_book": 100, "crayons": 100, "expo_eraser": 100,
        "glue_sticks": 70, "hinged_ruled_index_cards": 100, "irish_spring_soap": 100,
        "laugh_out_loud_jokes": 100, "reynolds_wrap": 100, "robots_dvd": 100, "robots_everywhere": 100,
        "scotch_sponges": 100, "speed_stick": 100, "tennis_ball_container": 100, "ticonderoga_pencils": 70,
        "tissue_box": 100, "flashlight": 100, "windex": 100, "mouse_traps": 90, "ice_cube_tray": 100,
        "burts_bees_baby_wipes": 100, "pie_plates": 50, "plastic_wine_glass": 70, "avery_binder": 100,
    },
    "CNA with Pincher": {
        "balloons": 100, "black_fashion_gloves": 90, "table_cloth": 70, "white_facecloth": 100, "marbles": 10,
        "bath_sponge": 80,
    },
    "HAF with Pincher": {"hand_weight": 10, "measuring_spoons": 10, "toilet_brush": 30, "duct_tape": 50},
}
#: The thesis's "Average Success" rows of Tables 4.3-4.5 (%).
THESIS_AVERAGE = {"CNA with vacuum": 92.08, "CNA with Pincher": 75.00, "HAF with Pincher": 25.00}

_COLORS = {
    R.GRASP_NOT_FOUND: "#7f7f7f", R.NOT_FEASIBLE: "#1f77b4", R.IMPRECISION: "#ff7f0e", R.SLIP: "#d62728",
    R.TEXTURE: "#9467bd", R.NOT_REACHABLE: "#2ca02c",
}


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def _fmt(v: float | None) -> str:
    return "" if v is None or not np.isfinite(v) else f"{v:.0f}"


def results_markdown(results: Sequence[TrialResults], *, thesis: bool = True) -> str:
    """Markdown: a summary over strategies, then per strategy the item table and the failure reasons.

    Parameters
    ----------
    results : sequence of TrialResults
        One per strategy.
    thesis : bool
        Add the thesis's numbers (Tables 4.3-4.5) beside the simulated ones where they exist.
    """
    lines = ["| Strategy | Items | Attempts/item | Average success % | Thesis % | Failures | Wall time (s) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for res in results:
        n_fail = sum(not r.success for r in res.records)
        ref = THESIS_AVERAGE.get(res.label) if thesis else None
        lines.append(f"| {res.label} | {len(res.items)} | {res.attempts} | {res.average:.1f} | "
                     f"{'' if ref is None else f'{ref:.2f}'} | {n_fail} | {res.wall_s:.1f} |")
    for res in results:
        ref_items = THESIS_SUCCESS.get(res.label, {}) if thesis else {}
        per_item = res.per_item()
        lines += ["", f"### {res.label}", "",
                  f"{res.attempts} attempts per item, seed {res.seed}, "
                  f"imprecision {res.config.get('imprecision', {})}, robot filter: "
                  f"{'on' if res.config.get('robot') else 'off'}.", "",
                  "| # | Item | Success % | Thesis % | Main failure |", "|---:|---|---:|---:|---|"]
        for i, (name, pct) in enumerate(per_item.items(), 1):
            lines.append(f"| {i} | {name} | {pct:.0f} | {_fmt(ref_items.get(name))} | {res.main_failure(name)} |")
        lines.append(f"| | **Average** | **{res.average:.2f}** | "
                     f"{'' if res.label not in THESIS_AVERAGE or not thesis else f'{THESIS_AVERAGE[res.label]:.2f}'} | |")
        counts = res.reason_counts()
        total = sum(counts.values())
        lines += ["", "| Failure reason | Count | Share % |", "|---|---:|---:|"]
        for reason, n in counts.items():
            lines.append(f"| {reason} | {n} | {100 * n / total if total else 0:.0f} |")
        details = res.detail_counts(top=8)
        if details:
            lines += ["", "Most frequent failure details:", ""]
            lines += [f"- {n} x {reason}: {text}" for reason, text, n in details]
        t = res.timing()
        lines += ["", f"Per attempt (median / p95): simulation {t['sim_s_median']:.3f} / {t['sim_s_p95']:.3f} s, "
                      f"planner {t['planner_s_median']:.3f} / {t['planner_s_p95']:.3f} s, "
                      f"robot {t['robot_s_median']:.3f} / {t['robot_s_p95']:.3f} s."]
    return "\n".join(lines) + "\n"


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
