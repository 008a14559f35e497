"""``graspkit pick``: a pick planned from the command line, as a table or JSON."""

from __future__ import annotations

import json

from graspkit.cli import demo_cloud_path, main


def test_pick_with_an_item_name_follows_its_table_row(capsys):
    assert main(["pick", str(demo_cloud_path()), "--item", "crayons", "--top", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    from graspkit.strategy.table import StrategyTable

    first = StrategyTable.default().strategies("crayons")[0]
    assert lines[0].startswith(first.label) and "grasp(s)" in lines[0]
    assert any(ln.startswith(f"chosen: {first.label}") for ln in lines)
    rows = [ln for ln in lines if ln.strip()[:1].isdigit()]
    assert [r.split()[0] for r in rows] == ["0", "1"]  # --top 2


def test_pick_json_has_the_strategy_trace_and_grasps(capsys):
    assert main(["pick", str(demo_cloud_path()), "--item", "crayons", "--json", "--top", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["strategy"]["planner"] == doc["trace"][-1]["strategy"]["planner"]
    assert doc["trace"] and all(t["time_s"] >= 0 for t in doc["trace"])
    assert len(doc["grasps"]["grasps"]) == 1 and doc["grasps"]["gripper"] == doc["strategy"]["gripper"]


def test_pick_of_an_unknown_file_is_an_error_without_a_traceback(tmp_path, capsys):
    assert main(["pick", str(tmp_path / "missing.pcd")]) == 2
    assert "missing.pcd" in capsys.readouterr().err
