"""Markdown tables of trial results, beside the thesis's numbers."""

from __future__ import annotations

from graspkit.evaluate.markdown import THESIS_AVERAGE, THESIS_SUCCESS, results_markdown
from graspkit.evaluate.trials import AttemptRecord, TrialResults


def _results(planner: str, outcomes: dict[str, list[bool]]) -> TrialResults:
    records = []
    for item, oks in outcomes.items():
        for i, ok in enumerate(oks):
            records.append(AttemptRecord(item=item, attempt=i, success=ok, reason="" if ok else "grasp not found",
                                         detail="" if ok else "no grasp", code=0, n_grasps=int(ok), sim_s=0.01,
                                         planner_s=0.02))
    n = max(len(v) for v in outcomes.values())
    return TrialResults(planner=planner, gripper="vacuum", attempts=n, seed=0, records=records)


def _item_rows(md: str, label: str) -> dict[str, list[str]]:
    block = md.split(f"### {label}", 1)[1].split("###", 1)[0]
    rows = {}
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 5 and cells[0].isdigit():
            rows[cells[1]] = cells
    return rows


def test_item_rows_carry_the_simulated_and_the_thesis_success():
    # composition_book is in thesis Table 4.3, "made_up_item" is not
    res = _results("cna", {"composition_book": [True, False, True, True], "made_up_item": [False, False]})
    assert res.label == "CNA with vacuum"
    rows = _item_rows(results_markdown([res]), res.label)
    thesis = THESIS_SUCCESS[res.label]
    assert rows["composition_book"][2] == f"{res.per_item()['composition_book']:.0f}" == "75"
    assert rows["composition_book"][3] == f"{thesis['composition_book']:.0f}"
    assert rows["made_up_item"][2] == "0" and rows["made_up_item"][3] == ""
    assert rows["made_up_item"][4] == res.main_failure("made_up_item") != ""


def test_summary_row_and_average_follow_the_results_and_thesis_flag():
    res = _results("cna", {"composition_book": [True, True], "crayons": [False, True]})
    md = results_markdown([res])
    summary = next(ln for ln in md.splitlines() if ln.startswith(f"| {res.label} |"))
    cells = [c.strip() for c in summary.strip("|").split("|")]
    assert cells[1:5] == ["2", "2", f"{res.average:.1f}", f"{THESIS_AVERAGE[res.label]:.2f}"]
    assert cells[5] == "1"  # one failed attempt
    plain = results_markdown([res], thesis=False)
    summary = next(ln for ln in plain.splitlines() if ln.startswith(f"| {res.label} |"))
    assert [c.strip() for c in summary.strip("|").split("|")][4] == ""
    assert all(row[3] == "" for row in _item_rows(plain, res.label).values())


def test_failure_reasons_add_up_to_the_failed_attempts():
    res = _results("centroid", {"a": [False, False, True], "b": [False, True, True]})
    md = results_markdown([res])
    block = md.split("| Failure reason | Count | Share % |", 1)[1].split("\n\n", 1)[0]
    counts = [int(ln.split("|")[2]) for ln in block.strip().splitlines()[1:]]
    assert sum(counts) == 3 == sum(not r.success for r in res.records)
    assert res.label not in THESIS_AVERAGE and f"| {res.label} | 2 | 3 | {res.average:.1f} |  |" in md
