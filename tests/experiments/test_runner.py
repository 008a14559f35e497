"""The ``--quick`` path of the chapter 4 reproduction, end to end (CLI, files, numbers)."""

from __future__ import annotations

import json

import pytest

from graspkit.cli import main
from graspkit.errors import InvalidParameterError
from graspkit.experiments.runner import ExperimentParams, planner_available, quick_params

ITEMS = "composition_book,duct_tape"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch4")
    rc = main(["experiments", "--out", str(out), "--quick", "--attempts", "1", "--items", ITEMS, "--no-progress",
               "--seed", "3"])
    assert rc == 0
    return out, json.loads((out / "experiments.json").read_text())


def test_quick_run_writes_every_page_and_figure(quick_run):
    out, _ = quick_run
    for name in ("index.md", "table_4_1.md", "tables_4_3_to_4_5.md", "table_4_6.md", "table_4_7.md", "agile_vs_haf.md",
                 "combined.md", "clutter_stow.md", "planning_times.png", "combined.png", "oracle.png",
                 "trials/results.md", "trials/items_per_strategy.png", "trials/success_per_strategy.png",
                 "trials/failures_cna_with_vacuum.png"):
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 100, name
    index = (out / "index.md").read_text()
    assert "seed 3" in index and "1 attempts per item" in index and "wall time" in index
    for link in ("table_4_1.md", "combined.md", "agile_vs_haf.md", "trials/results.md"):
        assert f"]({link})" in index
    assert "Share of the achievable % (oracle-liftable items)" in index
    tables = (out / "tables_4_3_to_4_5.md").read_text()
    assert tables.count("Share of the achievable: over the items") == 1  # the definition
    assert tables.count("Share of the achievable: **") >= 1  # one line per strategy run


def test_quick_run_numbers_are_consistent(quick_run):
    _, doc = quick_run
    assert doc["params"]["quick"] and doc["params"]["attempts"] == 1
    assert set(doc["oracle"]) == {"composition_book", "duct_tape"}
    for per in doc["oracle"].values():
        for d in per.values():
            assert 0 <= d["placements_ok"] <= d["placements"]
            assert 0.0 <= d["success_fraction"] <= 1.0
            assert d["liftable"] == (d["placements_ok"] >= 0.5 * d["placements"] and d["placements_ok"] > 0)
    cv = doc["trials"]["cna+vacuum"]
    assert set(cv["per_item"]) == {"composition_book", "duct_tape"}  # duct tape: CNA+vacuum second
    assert len(cv["records"]) == 2
    assert all(0.0 <= v <= 100.0 for v in cv["per_item"].values())
    comb = doc["combined"]
    assert comb["duct_tape"]["strategies"] == ["haf+pincher", "cna+vacuum"] or doc["availability"]["haf"]
    for d in comb.values():
        assert d["combined"] >= d["first"]
    assert doc["summary"]["combined"]["graspable_items"] == 2
    # the planning-time log has one entry per planner call
    assert len(doc["planner_calls"]["cna+vacuum"]) == 2
    assert doc["clutter"] == {"skipped": "quick mode (clutter and stow are not run)"}
    # share of the achievable = the strategy's mean success / the oracle's, over the oracle-liftable items
    a = doc["summary"]["strategies"]["CNA with vacuum"]["achievable"]
    ok = [n for n in cv["per_item"] if doc["oracle"][n]["vacuum"]["liftable"]]
    assert a["items"] == len(ok) and a["left_out"] == 2 - len(ok)
    if ok:
        o = [100 * doc["oracle"][n]["vacuum"]["placements_ok"] / doc["oracle"][n]["vacuum"]["placements"] for n in ok]
        assert a["share"] == pytest.approx(100 * sum(cv["per_item"][n] for n in ok) / sum(o))
    assert doc["params"]["obstacles"] is bool(ExperimentParams().obstacles)
    assert cv["config"]["obstacles"] is doc["params"]["obstacles"]


def test_same_seed_gives_the_same_trials(quick_run, tmp_path):
    _, doc = quick_run
    assert main(["experiments", "--out", str(tmp_path), "--quick", "--attempts", "1", "--items", "composition_book",
                 "--no-progress", "--no-figures", "--seed", "3"]) == 0
    again = json.loads((tmp_path / "experiments.json").read_text())
    a = [r["success"] for r in doc["trials"]["cna+vacuum"]["records"] if r["item"] == "composition_book"]
    b = [r["success"] for r in again["trials"]["cna+vacuum"]["records"]]
    assert a == b
    assert again["oracle"]["composition_book"] == doc["oracle"]["composition_book"]


def test_unknown_planner_is_reported_unavailable():
    assert "UnknownMethodError" in planner_available("no_such_planner", "pincher")
    assert planner_available("cna", "vacuum") == ""


def test_params_are_validated():
    with pytest.raises(InvalidParameterError, match="attempts"):
        ExperimentParams(attempts=0)
    with pytest.raises(InvalidParameterError, match="oracle_min_fraction"):
        ExperimentParams(oracle_min_fraction=0.0)
    q = quick_params(attempts=5)
    assert q.attempts == 2 and q.quick and len(q.items) == 3 and not q.clutter


def test_unknown_item_is_a_typed_error(tmp_path, capsys):
    assert main(["experiments", "--out", str(tmp_path), "--quick", "--items", "no_such_item", "--no-progress"]) == 2
    assert "no_such_item" in capsys.readouterr().err


def test_render_only_rewrites_the_pages_from_the_json(quick_run):
    out, doc = quick_run
    index = (out / "index.md").read_text()
    (out / "index.md").unlink()
    assert main(["experiments", "--out", str(out), "--render-only", "--no-figures"]) == 0
    again = (out / "index.md").read_text()
    assert again == index
    assert json.loads((out / "experiments.json").read_text())["summary"] == doc["summary"]


def test_one_stage_is_re_measured_into_a_saved_run(quick_run, tmp_path):
    import shutil

    out, doc = quick_run
    dst = tmp_path / "run"
    shutil.copytree(out, dst)
    assert main(["experiments", "--out", str(dst), "--quick", "--attempts", "1", "--items", ITEMS, "--no-progress",
                 "--no-figures", "--seed", "3", "--stages", "comparison", "--merge"]) == 0
    merged = json.loads((dst / "experiments.json").read_text())
    assert merged["oracle"] == doc["oracle"]  # kept
    assert merged["trials"]["cna+vacuum"]["records"] == doc["trials"]["cna+vacuum"]["records"]
    assert merged["comparison"].keys() == doc["comparison"].keys()
    assert len(merged["notes"]) == 1 and "re-measured comparison" in merged["notes"][0]
    assert "re-measured comparison" in (dst / "index.md").read_text()
    with pytest.raises(InvalidParameterError, match="stages"):
        ExperimentParams(stages=("everything",))


def test_merge_takes_the_re_measured_stages_settings_and_notes_the_kept_ones():
    from graspkit.experiments.runner import ExperimentResults, merge_results

    old = ExperimentResults(params=ExperimentParams(angle_error_deg=1.0, obstacles=False, stages=("oracle", "clutter")))
    new = ExperimentResults(params=ExperimentParams(angle_error_deg=2.0, obstacles=True, stages=("strategies",)))
    merged = merge_results(old, new)
    assert merged.params.angle_error_deg == 2.0 and merged.params.obstacles is True
    assert merged.params.stages == ("oracle", "strategies", "clutter")
    assert "(oracle, clutter) were measured with imprecision 1 cm / 1 deg, obstacles off" in merged.notes[0]
    assert "re-measured strategies" in merged.notes[1] and "2 deg, obstacles on" in merged.notes[1]
