"""The robust-against-nominal experiment in two worlds, on a small input."""

import pytest

from graspkit.errors import InvalidParameterError
from graspkit.cli import main
from graspkit.experiments.worlds import robust_vs_nominal, worlds_markdown


@pytest.fixture(scope="module")
def result():
    return robust_vs_nominal(attempts=2, strategies=[("cna", "vacuum"), ("cna", "pincher")],
                             items=["composition_book", "balloons"])


def test_rows_per_world_and_strategy_with_counts_within_the_attempts(result):
    rows = result["rows"]
    assert [(r["world"], r["planner"], r["gripper"]) for r in rows] == [
        ("default", "cna", "vacuum"), ("default", "cna", "pincher"), ("harsh", "cna", "vacuum"),
        ("harsh", "cna", "pincher")]
    # each strategy keeps the items the strategy table gives it: the book to the cup, the balloons to the fingers
    assert [sorted(r["per_item"]) for r in rows] == [["composition_book"], ["balloons"]] * 2
    for r in rows:
        for nominal, robust in r["per_item"].values():
            assert 0 <= nominal <= 2 and 0 <= robust <= 2
        assert r["nominal"] == pytest.approx(50.0 * sum(c[0] for c in r["per_item"].values()))
    cfg = result["config"]["worlds"]
    assert cfg["default"]["leakage_px"] == 2 and cfg["harsh"]["leakage_px"] == 0
    assert cfg["harsh"]["position_error_m"] > cfg["default"]["position_error_m"]


def test_markdown_has_a_line_per_row(result):
    md = worlds_markdown(result)
    assert md.count("| harsh |") == 2 and md.count("| default |") == 2
    assert "CNA + vacuum" in md


def test_bad_inputs_are_named():
    with pytest.raises(InvalidParameterError, match="world"):
        robust_vs_nominal(worlds=["moon"])
    with pytest.raises(InvalidParameterError, match="attempts"):
        robust_vs_nominal(attempts=0)


def test_command_writes_the_table_and_the_numbers(tmp_path, capsys):
    out = tmp_path / "worlds.md"
    assert main(["worlds", "--attempts", "1", "--items", "composition_book", "--out", str(out)]) == 0
    assert "| default | CNA + vacuum | 1 |" in out.read_text()
    assert out.with_suffix(".json").exists()
    assert "nominal / robust" in capsys.readouterr().out
