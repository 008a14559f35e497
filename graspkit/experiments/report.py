"""Write an :class:`~graspkit.experiments.runner.ExperimentResults` as ``docs/experiments/``.

``index.md`` (settings, wall time, goals, headline numbers, links), one page per table, the PNG
figures, ``trials/`` (the evaluation package's report: Figures 4.4-4.8) and ``experiments.json``.

References
----------
Thesis chapter 4.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from . import tables as T
from .oracle import ACHIEVABLE_DEFINITION, achievable_share
from .runner import ExperimentResults

__all__ = ["write_experiments", "summary", "agile_haf_stats", "planning_times"]

_LABELS = {"cna+vacuum": "CNA with vacuum", "cna+pincher": "CNA with Pincher", "haf+pincher": "HAF with Pincher"}
_THESIS_MAX_S = {"CNA (vacuum)": 2.0, "CNA (Pincher)": 2.0, "HAF": 11.0, "AGILE": 14.0}


def _write(path: Path, text: str) -> Path:
    from ..cloud.io import atomic_write_bytes

    atomic_write_bytes(path, text.encode())
    return path


def _tilt_deg(pose: Any) -> float:
    z = np.asarray(pose, dtype=float)[:3, 2]
    return float(np.degrees(np.arccos(np.clip(-z[2], -1.0, 1.0))))


def agile_haf_stats(res: ExperimentResults) -> dict[str, dict[str, Any]]:
    """The Table 1.2 numbers per planner (see :func:`graspkit.experiments.tables.agile_vs_haf_table`)."""
    from ..evaluate import reasons as R

    out: dict[str, dict[str, Any]] = {}
    for pl in ("HAF", "AGILE"):
        why = res.availability.get(pl.lower(), "")
        tr = res.comparison.get(pl)
        if why or tr is None:
            out[pl] = {"available": False, "why": why or "not run"}
            continue
        recs = tr.records
        planned = [r for r in recs if r.planner_s > 0]
        calls = res.planner_calls.get(f"{pl.lower()}+pincher (comparison)", [])
        tilts = np.concatenate([np.asarray(c["tilt_deg"], dtype=float) for c in calls]) if calls else np.zeros(0)
        best = [_tilt_deg(r.pose) for r in recs if r.pose is not None]
        n = max(len(recs), 1)
        out[pl] = {
            "available": True, "items": len(tr.items), "attempts": len(recs), "success": tr.average,
            "plan_median_s": float(np.median([r.planner_s for r in planned])) if planned else float("nan"),
            "plan_max_s": float(np.max([r.planner_s for r in planned])) if planned else float("nan"),
            "grasps_per_call": float(np.mean([c["n"] for c in calls])) if calls else float("nan"),
            "tilted_fraction": float(np.mean(tilts > 15.0)) if tilts.size else float("nan"),
            "tilted_best_fraction": float(np.mean(np.asarray(best) > 15.0)) if best else float("nan"),
            "not_found": 100.0 * sum(r.reason == R.GRASP_NOT_FOUND for r in recs) / n,
            "not_reachable": 100.0 * sum(r.reason == R.NOT_REACHABLE for r in recs) / n,
            "per_item": tr.per_item(),
            "achievable": achievable_share(tr.per_item(), res.oracle, "pincher"),
        }
    return out


def planning_times(res: ExperimentResults) -> dict[str, list[float]]:
    """Planning time per call (s) per planner label, for Figure 4.2."""
    def t(key: str) -> list[float]:
        return [float(c["time_s"]) for c in res.planner_calls.get(key, [])]

    haf = t("haf+pincher (comparison)") or t("haf+pincher")
    return {"CNA (vacuum)": t("cna+vacuum"), "CNA (Pincher)": t("cna+pincher"), "HAF": haf,
            "AGILE": t("agile+pincher (comparison)")}


def _share_line(a: dict[str, Any], gripper: str) -> str:
    """One sentence: the share of the achievable and what it is made of."""
    gripper = {"pincher": "Pincher"}.get(gripper, gripper)
    if not a["items"]:
        return f"Share of the achievable: n/a (no item the oracle can lift with the {gripper}, or no oracle run)."
    return (f"Share of the achievable: **{a['share']:.1f}%** (mean success {a['success']:.1f}% over the {a['items']} "
            f"items the oracle can lift with the {gripper}, whose oracle success is {a['oracle']:.1f}%; "
            f"{a['left_out']} item(s) left out).")


def _share_cell(a: dict[str, Any]) -> str:
    return "" if not a["items"] else f"{a['share']:.1f} ({a['items']} items)"


def _graspable(res: ExperimentResults) -> list[str]:
    return [n for n in res.combined if n not in res.table_notes]


def summary(res: ExperimentResults) -> dict[str, Any]:
    """Headline numbers: per-strategy averages, the combined scheme, the oracle's agreement, the goals."""
    from ..evaluate.reports import THESIS_AVERAGE, THESIS_SUCCESS

    strat = {}
    for key, tr in res.trials.items():
        lab = _LABELS.get(key, tr.label)
        _, avg = T.success_table(tr.per_item(), THESIS_SUCCESS.get(lab, {}), thesis_average=THESIS_AVERAGE.get(lab))
        strat[lab] = dict(avg, items=len(tr.items), attempts=tr.attempts,
                          achievable=achievable_share(tr.per_item(), res.oracle, tr.gripper))
    g = _graspable(res)
    comb = [res.combined[n]["combined"] for n in g]
    first = [res.combined[n]["first"] for n in g]
    oracle_ok = [n for n in g if any(v.get("liftable") for v in res.oracle.get(n, {}).values())]
    s: dict[str, Any] = {
        "strategies": strat,
        "overall_mean_of_strategies": float(np.mean([v["all"] for v in strat.values()])) if strat else float("nan"),
        "combined": {
            "graspable_items": len(g),
            "picked_pct": float(np.mean(comb)) if comb else float("nan"),
            "first_try_pct": float(np.mean(first)) if first else float("nan"),
            "picked_at_least_once": int(sum(res.combined[n]["picked_once"] for n in g)),
            "picked_pct_oracle_liftable": float(np.mean([res.combined[n]["combined"] for n in oracle_ok]))
            if oracle_ok else float("nan"),
            "oracle_liftable_items": len(oracle_ok),
        },
        "table_4_1_agreement": T.table_4_1_agreement(res.oracle),
    }
    return s


def _goals(res: ExperimentResults, s: dict[str, Any]) -> list[dict[str, Any]]:
    c = s["combined"]
    goals = [{"goal": "graspable items picked by the combined scheme (Table 4.7, try twice)", "target": ">= 90%",
              "measured": f"{c['picked_pct']:.1f}% of attempts over {c['graspable_items']} items "
                          f"({c['picked_at_least_once']} picked at least once)",
              "met": bool(c["picked_pct"] >= 90.0) if np.isfinite(c["picked_pct"]) else None,
              "note": f"thesis: 64% overall on the real robot; first try alone {c['first_try_pct']:.1f}%"}]
    sel = res.selector
    if sel.get("present"):
        doc = sel["sidecar"]
        goals.append({"goal": "learned selector within 3 points of the hand-made table on unseen items",
                      "target": "<= 3 points", "measured": _selector_line(doc), "met": _selector_met(doc),
                      "note": "from the selector's sidecar (its own held-out evaluation)"})
    else:
        goals.append({"goal": "learned selector within 3 points of the hand-made table on unseen items",
                      "target": "<= 3 points", "measured": "not measured", "met": None, "note": sel.get("why", "")})
    cl = res.clutter.get("clutter", {}) if isinstance(res.clutter, dict) else {}
    rows = cl.get("result") or []
    ran = [r for r in rows if isinstance(r, dict) and not r.get("skipped") and r.get("attempts")]
    if ran:
        head = next((r for r in ran if str(r["policy"]).startswith("clutter[") and "+" in str(r["policy"])), ran[0])
        best = max(ran, key=lambda r: r["percent_cleared"])
        others = "; ".join(f"{r['policy']} {r['percent_cleared']:.1f}%" for r in ran if r is not head)
        goals.append({"goal": "clutter clearing", "target": ">= 85% of items",
                      "measured": f"{head['percent_cleared']:.1f}% cleared by {head['policy']} "
                                  f"(pick success {head['success_rate']:.1f}%)",
                      "met": bool(head["percent_cleared"] >= 85.0),
                      "note": f"best policy {best['policy']} {best['percent_cleared']:.1f}%; others: {others}"})
    else:
        goals.append({"goal": "clutter clearing", "target": ">= 85% of items", "measured": "not measured",
                      "met": None, "note": cl.get("why", "") or str(res.clutter.get("skipped", ""))})
    fut = res.future if isinstance(res.future, dict) else {}
    rows = [r for r in fut.get("isolated", {}).get("rows", []) if np.isfinite(r["achievable"].get("share", np.nan))]
    if rows:
        from .future_report import GOAL_SHARE

        goals.append({"goal": "isolated items: AGILE and HAF with wide, share of the achievable",
                      "target": f">= {GOAL_SHARE:g}%",
                      "measured": "; ".join(f"{r['planner'].upper()} / {r['robot']} {r['achievable']['share']:.1f}%"
                                            for r in rows),
                      "met": bool(all(r["achievable"]["share"] >= GOAL_SHARE for r in rows)),
                      "note": "the future stage ([future.md](future.md))"})
    return goals


def _selector_eval(doc: dict[str, Any]) -> dict[str, Any]:
    ev = doc.get("held_out_items_evaluation") or doc.get("held_out") or {}
    return ev if isinstance(ev, dict) else {}


def _selector_line(doc: dict[str, Any]) -> str:
    """The held-out comparison in the selector's sidecar (``graspkit.training.selector``), in %."""
    ev = _selector_eval(doc)
    parts = []
    for key, name in (("selector_first_choice", "selector"), ("table_4_7_first_choice", "Table 4.7"),
                      ("always_cna_vacuum", "always CNA+vacuum"), ("oracle_any_strategy", "best in hindsight")):
        v = ev.get(key)
        if isinstance(v, (int, float)) and np.isfinite(v):
            parts.append(f"{name} {100 * v:.1f}%")
    if not parts:
        return "no held-out evaluation in the sidecar"
    extra = f" (first-choice success on {ev.get('graspable_segments', '?')} held-out segments of " \
            f"{ev.get('items', '?')} items, {ev.get('folds', '?')}-fold grouped by item)"
    return ", ".join(parts) + extra


def _selector_met(doc: dict[str, Any]) -> bool | None:
    ev = _selector_eval(doc)
    sel, tab = ev.get("selector_first_choice"), ev.get("table_4_7_first_choice")
    if isinstance(sel, (int, float)) and isinstance(tab, (int, float)) and np.isfinite(sel) and np.isfinite(tab):
        return bool(100.0 * (tab - sel) <= 3.0)
    return None


def _non_default_flags(p: Any) -> str:
    from .runner import ExperimentParams

    if p.quick:
        return ""
    d = ExperimentParams()
    flags = [("oracle_placements", "--oracle-placements"), ("oracle_candidates", "--oracle-candidates"),
             ("clutter_rounds", "--clutter-rounds"), ("stow_runs", "--stow-runs")]
    out = "".join(f" {flag} {getattr(p, k)}" for k, flag in flags if getattr(p, k) != getattr(d, k))
    if p.position_error_m != d.position_error_m:
        out += f" --position-error-cm {p.position_error_m * 100:g}"
    if p.angle_error_deg != d.angle_error_deg:
        out += f" --angle-error-deg {p.angle_error_deg:g}"
    if p.obstacles != d.obstacles:
        out += " --obstacles" if p.obstacles else " --no-obstacles"
    return out


def write_experiments(res: ExperimentResults, out_dir: str | Path, *, figures: bool = True) -> dict[str, Path]:
    """Write every page, figure and ``experiments.json`` of a run into ``out_dir``.

    Returns
    -------
    dict of str to Path
    """
    from ..evaluate.reports import THESIS_AVERAGE, THESIS_SUCCESS, write_report
    from ..scene.catalog import load_catalog
    from .figures import plot_combined, plot_oracle, plot_planning_times

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p = res.params
    paths: dict[str, Path] = {}
    catalog = load_catalog()
    s = summary(res)
    head = (f"Seed {p.seed}, {p.attempts} attempts per item and strategy, robot imprecision "
            f"{p.position_error_m * 100:.1f} cm / {p.angle_error_deg:.1f} deg (mean), "
            f"{'quick mode' if p.quick else 'full run'}.\n")

    # Table 4.1
    md = ["# Table 4.1: which gripper can lift each item (oracle)", "", head,
          f"The oracle replaces the thesis's hand-guided test (section 4.1.1): each item rests in "
          f"{p.oracle_placements} random stable poses alone in the tote; a noise-free render gives its visible "
          f"surface; {p.oracle_candidates} vacuum cups along surface normals plus {p.oracle_candidates} straight "
          f"down, or {p.oracle_candidates} 6-DoF Pincher hands plus {p.oracle_candidates} top-down Pincher hands, "
          f"are scored with the outcome model without robot imprecision. An item is liftable when at least "
          f"{p.oracle_min_fraction:.0%} of its placements have a successful pose.", "",
          T.table_4_1(res.oracle), "", "![oracle](oracle.png)", ""]
    paths["table_4_1"] = _write(out / "table_4_1.md", "\n".join(md))

    # Tables 4.3-4.5
    md = ["# Tables 4.3, 4.4, 4.5: objects in isolation", "", head,
          "Each strategy runs on the items that list it in Table 4.7 (any priority), with the item's CNA shape "
          f"(plane or cylinder). HAF (and AGILE) grasps go through Baxter's reachability filter "
          f"({', '.join(p.robot_planners)}); CNA's do not (its preassigned wrist rolls keep it reachable, "
          "section 5.3). Thesis numbers are Tables 4.3-4.5 (10 attempts on the real Baxter); the thesis did not "
          "test every Table 4.7 item with its strategy, so a second average is given over the thesis's items.", "",
          ACHIEVABLE_DEFINITION, ""]
    for key in ("cna+vacuum", "cna+pincher", "haf+pincher"):
        lab = _LABELS[key]
        tr = res.trials.get(key)
        num = {"cna+vacuum": "4.3", "cna+pincher": "4.4", "haf+pincher": "4.5"}[key]
        md += [f"## Table {num}: {lab}", ""]
        if tr is None:
            why = res.availability.get(key.split("+")[0], "") or "no item selected"
            md += [f"Not run: {why}.", ""]
            continue
        prio = {n: prm for n, prm in ((n, next((s_["priority"] for s_ in res.table.get(n, [])
                                                if f"{s_['planner']}+{s_['gripper']}" == key), "")) for n in tr.items)}
        text, avg = T.success_table(tr.per_item(), THESIS_SUCCESS.get(lab, {}), thesis_average=THESIS_AVERAGE.get(lab),
                                    main_failure={n: tr.main_failure(n) for n in tr.items}, priority=prio)
        counts = tr.reason_counts()
        md += [text, _share_line(s["strategies"][lab]["achievable"], tr.gripper), "",
               "Failures: " + ", ".join(f"{k} {v}" for k, v in counts.items() if v) + ".", "",
               f"![success per item](trials/success_per_item_{lab.lower().replace(' ', '_')}.png)", ""]
    md += ["Figures 4.4-4.8 (items per strategy, success per strategy, failure-reason pies) and the per-attempt "
           "details are in [trials/results.md](trials/results.md).", ""]
    paths["tables_4_3_4_5"] = _write(out / "tables_4_3_to_4_5.md", "\n".join(md))

    # Table 4.6 and 4.7
    t46 = {}
    for n in res.oracle if res.oracle else res.table:
        reason = res.table_notes.get(n) or (catalog[n].no_grasp_reason if n in catalog else None)
        if reason:
            strategies = " then ".join(f"{x['planner']}+{x['gripper']}" for x in res.table.get(n, []))
            t46[n] = {"reason": reason, "oracle": res.oracle.get(n), "table_4_7": strategies}
    md = ["# Table 4.6: objects with no grasping scenario", "", head,
          "The thesis's reasons, with the oracle's verdict per gripper (its most frequent failure when not "
          "liftable). Two of them (fiskars_scissors, poland_spring_water) still have a CNA+vacuum entry in "
          "Table 4.7; the combined-scheme goal leaves all Table 4.6 items out.", "", T.table_4_6(t46)]
    paths["table_4_6"] = _write(out / "table_4_6.md", "\n".join(md))
    md = ["# Table 4.7: the strategy table as used", "",
          "`graspkit.strategy.StrategyTable.default()` (bundled `graspkit/data/strategy_table_arc2017.json`); "
          "1 = first try, 2 = second try. Parameters other than CNA's default plane shape are shown.", "",
          T.table_4_7(res.table)]
    paths["table_4_7"] = _write(out / "table_4_7.md", "\n".join(md))

    # AGILE vs HAF
    st = agile_haf_stats(res)
    md = ["# AGILE vs HAF (thesis Table 1.2, measured)", "", head,
          "Both with the Pincher and Baxter's reachability filter, on the same items and scenes: Table 4.1's "
          "Pincher items plus HAF's Table 4.7 items. A grasp is tilted when its approach is more than 15 deg off "
          "straight down. Planning time is the planner call alone.", "", T.agile_vs_haf_table(st), "",
          ACHIEVABLE_DEFINITION, ""]
    for pl, d in st.items():
        if d.get("available"):
            md += [f"{pl}: " + _share_line(d["achievable"], "Pincher"), "",
                   f"{pl} per item: " + ", ".join(f"{k} {v:.0f}%" for k, v in d["per_item"].items()), ""]
    paths["agile_vs_haf"] = _write(out / "agile_vs_haf.md", "\n".join(md))

    # combined
    c = s["combined"]
    md = ["# The combined scheme (Table 4.7, try twice)", "", head,
          "Per attempt, the item's first Table 4.7 strategy (the order `graspkit.strategy.Picker` uses) is executed; "
          "if it fails for any reason, the second strategy is tried on the same scene. Both outcomes are the "
          "strategies' own trials above (scenes are seeded by item and attempt, so the second try sees the scene "
          "the first one left: nothing moves when a grasp fails in simulation).", "",
          f"**{c['picked_pct']:.1f}%** of attempts pick the item over the {c['graspable_items']} graspable items "
          f"(a Table 4.7 strategy and not in Table 4.6); first try alone {c['first_try_pct']:.1f}%; "
          f"{c['picked_at_least_once']} of {c['graspable_items']} items were picked at least once. Over the "
          f"{c['oracle_liftable_items']} of them the oracle finds liftable: {c['picked_pct_oracle_liftable']:.1f}%. "
          f"Thesis: 64% overall on the real robot (Figure 4.5, the mean of the three strategy averages).", "",
          T.combined_table({n: res.combined[n] for n in _graspable(res)}), "",
          "Not counted (Table 4.6): " + (", ".join(
              f"{n} {res.combined[n]['combined']:.0f}%" for n in res.combined if n in res.table_notes) or "none") + ".",
          "", "![combined](combined.png)", ""]
    paths["combined"] = _write(out / "combined.md", "\n".join(md))

    # clutter and stow, selector
    md = ["# Clutter clearing, the stow task and the learned selector", ""]
    for key, title in (("clutter", "Clutter clearing"), ("dense", "Dense clutter, whole frame"), ("stow", "Stow task")):
        d = res.clutter.get(key, {}) if isinstance(res.clutter, dict) else {}
        md += [f"## {title}", ""]
        if not d:
            md += [f"Not run ({res.clutter.get('skipped', 'not requested')}).", ""]
        elif not d.get("present"):
            md += [f"Not available: {d.get('why', '')}.", ""]
        else:
            md += [f"From `{d['function']}` ({d.get('doc', '')}); {d.get('wall_s', 0):.0f} s.", ""]
            md += [d["markdown"]] if d.get("markdown") else ["```json", json.dumps(d["result"], indent=1)[:6000], "```"]
            md += [""]
    md += ["## Learned selector", ""]
    if res.selector.get("present"):
        md += ["From `graspkit/data/selector.json` (the selector's sidecar: its own held-out evaluation):", "",
               "```json", json.dumps(res.selector["sidecar"], indent=1)[:6000], "```", ""]
    else:
        md += [f"Absent: {res.selector.get('why', '')}.", ""]
    paths["clutter_stow"] = _write(out / "clutter_stow.md", "\n".join(md))

    # AGILE vs HAF with the wide gripper, Baxter and the UR5 (the future stage)
    from .future_report import write_future

    paths.update(write_future(res.future, out, figures=figures))

    # the evaluation package's report (Figures 4.4-4.8) and ours
    strategies = [res.trials[k] for k in ("cna+vacuum", "cna+pincher", "haf+pincher") if k in res.trials]
    if strategies:
        paths.update({f"trials_{k}": v for k, v in write_report(strategies, out / "trials", figures=figures).items()})
    if figures:
        paths["figure_4_2"] = plot_planning_times(planning_times(res), out / "planning_times.png",
                                                  thesis_max_s=_THESIS_MAX_S)
        if res.combined:
            paths["combined_png"] = plot_combined({n: res.combined[n] for n in _graspable(res)}, out / "combined.png")
        if res.oracle:
            paths["oracle_png"] = plot_oracle(res.oracle, T.THESIS_TABLE_4_1, out / "oracle.png")
    times = planning_times(res)

    # index
    goals = _goals(res, s)
    strat_rows = []
    for lab, v in s["strategies"].items():
        strat_rows.append([lab, v["items"], f"{v['all']:.2f}", _share_cell(v["achievable"]), f"{v['thesis_items']:.2f}",
                           "" if not np.isfinite(v["thesis"]) else f"{v['thesis']:.2f}"])
    for pl, d in st.items():
        if d.get("available"):
            strat_rows.append([f"{pl} with Pincher (AGILE vs HAF items)", d["items"], f"{d['success']:.2f}",
                               _share_cell(d["achievable"]), "", ""])
    time_rows = [[k, len(v), f"{np.median(v):.3f}" if v else "", f"{np.max(v):.3f}" if v else "",
                  {"CNA (vacuum)": "up to 2", "CNA (Pincher)": "up to 2", "HAF": "up to 11", "AGILE": "up to 14"}[k]]
                 for k, v in times.items()]
    agr = s["table_4_1_agreement"]
    avail = ", ".join(f"{k}: {'available' if not v else 'unavailable (' + v[:120] + ')'}"
                      for k, v in res.availability.items())
    stages = ", ".join(f"{k} {v:.0f} s" for k, v in res.stage_s.items())
    md = [
        "# Thesis chapter 4, reproduced in simulation", "",
        "Generated by `graspkit experiments --out " + str(out_dir) + (" --quick" if p.quick else "")
        + f" --seed {p.seed} --attempts {p.attempts}" + (f" --items {','.join(p.items)}" if p.items else "")
        + _non_default_flags(p) + "`.", "",
        f"- seed {p.seed}; {p.attempts} attempts per item and strategy (the thesis: 10); "
        f"{len(res.oracle) or len(res.table)} items",
        f"- robot imprecision: mean position error {p.position_error_m * 100:.1f} cm, mean angle error "
        f"{p.angle_error_deg:.1f} deg (`graspkit.evaluate.ImprecisionParams`); sensor noise and segmentation "
        "leakage as in `graspkit.evaluate.isolated_trials`",
        f"- Baxter reachability filter on: {', '.join(p.robot_planners)}",
        "- obstacles: " + ("the trials pass each planner the rest of the frame (tote walls and floor) as `obstacles=`"
                           if p.obstacles else "none passed to the planners"),
        f"- Table 4.1 oracle: {p.oracle_placements} placements per item, {p.oracle_candidates} poses per sampler; "
        + (f"clutter: {p.clutter_rounds} totes of {p.clutter_items} items per policy; stow: {p.stow_runs} "
           "15-minute run(s) of 20 items per policy" if p.clutter else "clutter and stow not run"),
        f"- wall time {res.wall_s:.0f} s ({res.wall_s / 60:.1f} min) on this machine ({stages})",
        f"- planners: {avail}",
        f"- versions: {', '.join(f'{k} {v}' for k, v in res.versions.items())}",
        *[f"- note: {n}" for n in res.notes], "",
        "## Goals (issue 9, item 6)", "", T.goals_table(goals), "",
        "## Headline numbers", "",
        T.markdown_table(["Strategy", "Items", "Average success % (sim, all items)",
                          "Share of the achievable % (oracle-liftable items)",
                          "Average % (sim, the thesis's items)", "Thesis average %"], strat_rows, "lrrrrr"),
        ACHIEVABLE_DEFINITION, "",
        f"Mean of the strategy averages: {s['overall_mean_of_strategies']:.1f}% (thesis: 64%, Figure 4.5).", "",
        "Table 4.1 oracle vs the thesis's marks: " + "; ".join(
            f"{g}: {a['agree']}/{a['items']} agree ({a['oracle_only']} oracle only, {a['thesis_only']} thesis only)"
            for g, a in agr.items()) + ".", "",
        "Planning time per call (Figure 4.2):", "",
        T.markdown_table(["Planner", "Calls", "Median (s)", "Max (s)", "Thesis (s)"], time_rows, "lrrrl"),
        "## Pages", "",
        "- [Table 4.1: gripper per item, oracle vs thesis](table_4_1.md) ([figure](oracle.png))",
        "- [Tables 4.3, 4.4, 4.5: success per item per strategy](tables_4_3_to_4_5.md)",
        "- [Table 4.6: items with no grasping scenario](table_4_6.md)",
        "- [Table 4.7: the strategy table as used](table_4_7.md)",
        "- [Figure 4.2: planning time per planner](planning_times.png)",
        "- Figures 4.4-4.8: [items per strategy](trials/items_per_strategy.png), "
        "[success per strategy](trials/success_per_strategy.png), failure reasons of "
        "[CNA with vacuum](trials/failures_cna_with_vacuum.png), [CNA with Pincher](trials/failures_cna_with_pincher.png), "
        "[HAF with Pincher](trials/failures_haf_with_pincher.png); all attempts in [trials/results.md](trials/results.md)",
        "- [AGILE vs HAF (Table 1.2, measured)](agile_vs_haf.md)",
        "- [The combined scheme: Table 4.7, try twice](combined.md) ([figure](combined.png))",
        "- [Clutter clearing, stow task, learned selector](clutter_stow.md)",
        "- [AGILE vs HAF with the wide gripper, Baxter and the UR5, isolated and in clutter](future.md)"
        + (" ([figure](future.png))" if res.future.get("present") else ""),
        "- [experiments.json](experiments.json): every number above and every attempt", "",
        "## Imprecision of these numbers", "",
        f"With {p.attempts} attempts an item's success % has a binomial standard error of up to "
        f"{100 * 0.5 / np.sqrt(p.attempts):.0f} points (at 50%); a strategy average over n items about "
        f"{100 * 0.5 / np.sqrt(p.attempts):.0f}/sqrt(n) points at most. The thesis's numbers carry the same "
        "sampling error (10 attempts). The simulation's outcome model is a documented approximation "
        "(docs/evaluation.md), not the real gripper: its blind spots move whole items, not a few points.", "",
    ]
    paths["index"] = _write(out / "index.md", "\n".join(md))
    doc = res.to_dict()
    doc["summary"] = s
    doc["goals"] = goals
    doc["agile_vs_haf"] = st
    paths["json"] = _write(out / "experiments.json", json.dumps(_clean_json(doc), indent=1))
    return paths


def _clean_json(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _clean_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_json(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    return obj
