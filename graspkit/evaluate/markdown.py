"""Markdown tables of trial results, beside the thesis's numbers (Tables 4.3-4.5).

Needs nothing of the trials but the attributes of their results, so :mod:`.trials` and
:mod:`.reports` both use it without importing each other in a circle.

References
----------
Thesis Tables 4.3-4.5.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

__all__ = ["THESIS_SUCCESS", "THESIS_AVERAGE", "results_markdown"]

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


def _fmt(v: float | None) -> str:
    return "" if v is None or not np.isfinite(v) else f"{v:.0f}"


def results_markdown(results: Sequence[Any], *, thesis: bool = True) -> str:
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
