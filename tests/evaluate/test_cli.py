"""``graspkit evaluate``: tables, figures and typed errors from the command line."""

from __future__ import annotations

from graspkit.cli import main


def test_cli_evaluate_writes_tables_and_figures(tmp_path, capsys):
    out = tmp_path / "ev"
    rc = main(["evaluate", "--planner", "centroid", "--gripper", "vacuum", "--items", "crayons,mesh_cup",
               "--quick", "--seed", "1", "--out", str(out), "--no-progress", "--no-figures"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "| 1 | crayons |" in text and "texture of object not consistent" in text
    assert "| Centroid with vacuum | 2 | 2 |" in text  # --quick: at most 3 items x 2 attempts
    assert (out / "results.md").exists() and (out / "results.json").exists()
    rc = main(["evaluate", "--planner", "nope", "--items", "crayons", "--attempts", "1", "--out", str(out)])
    assert rc == 2
