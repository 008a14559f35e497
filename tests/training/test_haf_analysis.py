"""The HAF oracle ceiling runs on the simulator and returns rates."""

from __future__ import annotations

from graspkit.training.haf_analysis import oracle_ceiling


def test_oracle_ceiling_on_one_scene() -> None:
    res = oracle_ceiling(["duct_tape"], "pincher", scenes=1, executions=4, rng=0)
    r = res["duct_tape"]
    assert 0.0 <= r["success"] <= 1.0
    assert r["nominal"] in (0.0, 1.0)
    assert len(r["per_scene"]) == 1
