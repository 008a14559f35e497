"""The ``future`` stage's page: AGILE against HAF with ``wide``, isolated and in clutter, per robot.

:func:`future_tables` turns :func:`graspkit.experiments.future.run_future`'s result into the two
markdown tables; :func:`plot_future` draws them (success and share of the achievable per robot,
items cleared, planning time per call); :func:`write_future` writes ``future.md`` and
``future.png``.

References
----------
Thesis Table 1.2 and chapter 6.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .tables import markdown_table

__all__ = ["GOAL_SHARE", "future_tables", "future_goal_line", "plot_future", "write_future"]

#: The isolated-item goal: each planner with ``wide`` at this share (%) of the achievable or more.
GOAL_SHARE = 80.0

_PLANNER = {"agile": "AGILE", "haf": "HAF"}
_ROBOT = {"none": "no robot", "baxter": "Baxter (compensated)", "ur5": "UR5"}


def _pct(v: Any) -> str:
    return "n/a" if v is None or not np.isfinite(float(v)) else f"{float(v):.1f}"


def _sec(v: Any) -> str:
    return "n/a" if v is None or not np.isfinite(float(v)) else f"{float(v):.2f}"


def _top(counts: Mapping[str, int], k: int = 2) -> str:
    items = sorted(((a, b) for a, b in counts.items() if b), key=lambda kv: -kv[1])[:k]
    return ", ".join(f"{a} {b}" for a, b in items) or "-"


def future_tables(fut: Mapping[str, Any]) -> tuple[str, str]:
    """``(isolated, clutter)`` markdown tables of a ``future`` result."""
    stats = fut.get("isolated", {}).get("stats", {})
    rows = []
    for r in fut.get("isolated", {}).get("rows", []):
        a = r["achievable"]
        share = a.get("share")
        met = "" if share is None or not np.isfinite(float(share)) else ("yes" if share >= GOAL_SHARE else "**no**")
        st = stats.get(r["planner"], {})
        rows.append([f"{_PLANNER.get(r['planner'], r['planner'])} + wide", _ROBOT.get(r["robot"], r["robot"]),
                     f"{_pct(r['success'])} ({r['successes']} / {r['attempts']})", _pct(share), met,
                     _pct(r["not_found"]), _pct(r["not_reachable"]), _top(r["reasons"]),
                     f"{_sec(st.get('plan_median_s'))} / {_sec(st.get('plan_mean_s'))}"])
    iso = markdown_table(["planner", "robot", "success % (attempts)", "share of achievable %", f">= {GOAL_SHARE:g} %",
                          "no grasp %", "not reachable %", "main failures", "planning s / call (median / mean)"],
                         rows, "llrrlrrlr")
    cstats = fut.get("clutter", {}).get("stats", {})
    rows = []
    for r in fut.get("clutter", {}).get("rows", []):
        if r.get("skipped"):
            rows.append([f"{_PLANNER.get(r['planner'], r['planner'])} + wide", _ROBOT.get(r["robot"], r["robot"]),
                         "skipped: " + str(r["skipped"])[:80], "", "", "", "", "", ""])
            continue
        st = cstats.get(r["planner"], {})
        ends = ", ".join(f"{k} {v}" for k, v in r["round_end"].items())
        rows.append([f"{_PLANNER.get(r['planner'], r['planner'])} + wide", _ROBOT.get(r["robot"], r["robot"]),
                     f"{r['rounds']} / {r['items']}", r["attempts"], _pct(r["success_rate"]),
                     f"{_pct(r['percent_cleared'])} ({r['cleared_items']})", r["not_reachable"], ends,
                     f"{_sec(st.get('plan_median_s'))} / {_sec(st.get('plan_mean_s'))}"])
    clu = markdown_table(["planner", "robot", "totes / items", "picks", "pick success %", "items cleared % (n)",
                          "picks with no reachable grasp", "tote ends", "planning s / pick (median / mean)"],
                         rows, "llrrrrrlr")
    return iso, clu


def future_goal_line(fut: Mapping[str, Any]) -> str:
    """One sentence per planner and robot: the share of the achievable against :data:`GOAL_SHARE`."""
    parts = []
    for r in fut.get("isolated", {}).get("rows", []):
        s = r["achievable"].get("share")
        if s is None or not np.isfinite(float(s)):
            continue
        parts.append(f"{_PLANNER.get(r['planner'], r['planner'])} / {_ROBOT.get(r['robot'], r['robot'])} "
                     f"{float(s):.1f} % ({'met' if s >= GOAL_SHARE else 'not met'})")
    if not parts:
        return "Goal (isolated items, >= 80 % of the achievable): not measured (no oracle-liftable item)."
    return f"Goal (isolated items, >= {GOAL_SHARE:g} % of the achievable): " + "; ".join(parts) + "."


def plot_future(fut: Mapping[str, Any], path: str | Path) -> Path:
    """Three panels: isolated success and share of the achievable, clutter items cleared, planning time."""
    from .figures import _pyplot

    plt = _pyplot()
    planners = list(dict.fromkeys(r["planner"] for r in fut.get("isolated", {}).get("rows", [])
                                  + fut.get("clutter", {}).get("rows", [])))
    robots = list(fut.get("robots", _ROBOT))
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.2))
    width = 0.8 / max(len(robots), 1)
    colors = ["#7f7f7f", "#d62728", "#1f77b4"]
    x = np.arange(len(planners))

    def bars(ax: Any, rows: list[dict[str, Any]], value: Any, title: str, ylabel: str) -> None:
        for j, rob in enumerate(robots):
            v = [next((value(r) for r in rows if r["planner"] == pl and r["robot"] == rob), np.nan) for pl in planners]
            v = np.asarray([np.nan if q is None else q for q in v], dtype=float)
            xs = x + (j - (len(robots) - 1) / 2) * width
            ax.bar(xs, np.nan_to_num(v), width, color=colors[j % 3], label=_ROBOT.get(rob, rob))
            for xi, vi in zip(xs, v):
                ax.text(xi, (0.0 if not np.isfinite(vi) else vi) + 1.5, "n/a" if not np.isfinite(vi) else f"{vi:.0f}",
                        ha="center", va="bottom", fontsize=7)
        ax.set_xticks(x, [f"{_PLANNER.get(p, p)} + wide" for p in planners])
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)

    iso = fut.get("isolated", {}).get("rows", [])
    bars(axes[0], iso, lambda r: r["achievable"].get("share"), "Isolated items: share of the achievable",
         "% of the oracle's success")
    axes[0].axhline(GOAL_SHARE, color="k", ls="--", lw=1, label=f"goal: {GOAL_SHARE:g} %")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, fontsize=8, loc="lower center", ncol=4, frameon=False)
    clu = [r for r in fut.get("clutter", {}).get("rows", []) if not r.get("skipped")]
    bars(axes[1], clu, lambda r: r["percent_cleared"], "Clutter: items cleared", "% of the items in the totes")
    ax = axes[2]
    calls = fut.get("isolated", {}).get("calls", {})
    ccalls = fut.get("clutter", {}).get("calls", {})
    data, labels = [], []
    for pl in planners:
        for lab, src in (("isolated", calls), ("clutter", ccalls)):
            t = [c["time_s"] for c in src.get(pl, [])]
            if t:
                data.append(t)
                labels.append(f"{_PLANNER.get(pl, pl)}\n{lab}")
    if data:
        ax.boxplot(data, widths=0.5, showfliers=True)
        ax.set_xticks(np.arange(1, len(data) + 1), labels, fontsize=8)
        ax.set_yscale("log")
    ax.set_title("Planning time per call (one call per input)", fontsize=10)
    ax.set_ylabel("s (log scale)")
    ax.grid(axis="y", alpha=0.3, which="both")
    fig.suptitle(f"AGILE vs HAF with the wide gripper: {len(fut.get('items', []))} isolated items x "
                 f"{fut.get('attempts', '?')} attempts, {fut.get('totes', '?')} totes", fontsize=11)
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def write_future(fut: Mapping[str, Any], out_dir: str | Path, *, head: str = "", figures: bool = True
                 ) -> dict[str, Path]:
    """Write ``future.md`` (and ``future.png``) into ``out_dir``; nothing but a note when the stage did not run."""
    from ..cloud.io import atomic_write_bytes

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    md = ["# AGILE vs HAF with the wide gripper, on Baxter and the UR5 (thesis Table 1.2, chapter 6)", "", head]
    if not fut or not fut.get("present"):
        md += ["Not run: add the `future` stage (`graspkit experiments --stages future --merge`).", ""]
    else:
        iso, clu = future_tables(fut)
        n_items = fut["tote_items"]
        n_items = f"{n_items[0]}-{n_items[1]}" if isinstance(n_items, (list, tuple)) else n_items
        err = fut.get("imprecision", [0.01, 1.0])
        liftable = sum(bool(v.get("wide", {}).get("liftable")) for v in fut.get("oracle", {}).values())
        md += [f"Seed {fut['seed']}; robot imprecision {err[0] * 100:g} cm / {err[1]:g} deg; stage time "
               + ", ".join(f"{k} {v:.0f} s" for k, v in fut.get("stage_s", {}).items()) + ".", "",
               "Robot judges: " + "; ".join(f"`{k}`: {v}" for k, v in fut["robots"].items())
               + ". The executed grasp is the first one the judge keeps. Each planner call is made once per input "
               "and replayed for the three judges (same scenes, same random streams), so the judges differ only by "
               "the robot filter; the planning time is that of the calls made.", ""]
        if fut.get("unavailable"):
            md += ["Unavailable planners: " + "; ".join(f"{k}: {v}" for k, v in fut["unavailable"].items()), ""]
        md += ["## Isolated items", "",
               f"{len(fut['items'])} items the `wide` gripper is compatible with ({', '.join(fut['items'])}), "
               f"{fut['attempts']} attempts each, `graspkit.evaluate.isolated_trials` with the rest of the frame "
               f"(tote floor and walls) as `obstacles`. The Table 4.1 oracle for `wide` lifts {liftable} of them; "
               "the share of the achievable is the success over those items divided by the oracle's.", "",
               iso, future_goal_line(fut), "",
               "## Clutter", "",
               f"`graspkit.experiments.clear_tote.clear_tote`: {fut['totes']} seeded totes of {n_items} stacked items "
               "per planner and judge (the same totes for all), the planner alone in clutter mode on the whole frame "
               "(`CloudPolicy(\"clutter\", (\"wide\",), {\"planners\": (planner,)})`), until the tote is empty, no "
               "grasp is found or 3 picks fail in a row"
               + (f", at most {fut['max_picks']} picks per tote" if fut.get("max_picks") else "") + ".", "",
               clu, "", "![AGILE vs HAF with the wide gripper](future.png)", ""]
        details = sorted({d for r in fut.get("clutter", {}).get("rows", []) for d in r.get("not_found_details", [])})
        if details:
            md += ["Why no grasp was returned in clutter: " + "; ".join(f"`{d}`" for d in details[:8]) + ".", ""]
        if figures:
            paths["future_png"] = plot_future(fut, out / "future.png")
    paths["future"] = out / "future.md"
    atomic_write_bytes(paths["future"], "\n".join(md).encode())
    return paths
