"""Reports of trial results: JSON round trip, markdown beside the thesis, figures."""

from __future__ import annotations

import json

from graspkit.evaluate import TrialResults, write_report
from graspkit.evaluate.reports import load_results, results_markdown


def test_results_json_round_trip(centroid_run, tmp_path):
    back = TrialResults.from_dict(json.loads(centroid_run.to_json()))
    assert back.per_item() == centroid_run.per_item()
    assert back.reason_counts() == centroid_run.reason_counts()
    paths = write_report([centroid_run], tmp_path, figures=False)
    assert load_results(paths["json"])[0].records == centroid_run.records


def test_report_files_and_thesis_columns(centroid_run, tmp_path):
    cna_like = TrialResults.from_dict({**centroid_run.to_dict(), "planner": "cna"})
    assert cna_like.label == "CNA with vacuum"
    md = results_markdown([centroid_run, cna_like])
    assert f"### {cna_like.label}" in md and f"### {centroid_run.label}" in md and "**Average**" in md
    paths = write_report([centroid_run, cna_like], tmp_path)
    for key in ("markdown", "json", "success_per_strategy", "items_per_strategy",
                "failures_cna_with_vacuum", "success_per_item_centroid_with_vacuum"):
        assert paths[key].exists() and paths[key].stat().st_size > 1000, key
    assert paths["success_per_strategy"].read_bytes()[:4] == b"\x89PNG"
