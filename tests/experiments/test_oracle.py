"""The Table 4.1 oracle: a pose search per item and gripper."""

from __future__ import annotations

from graspkit.experiments.oracle import oracle_item


def test_oracle_finds_the_book_liftable_by_suction():
    d = oracle_item("composition_book", "vacuum", placements=1, candidates=30, rng=0)
    assert d["liftable"] and d["success_fraction"] > 0.05
    assert d["placements"] == 1 and d["placements_ok"] == 1 and d["poses"] > 0


def test_oracle_is_reproducible_and_its_counts_are_consistent():
    a = oracle_item("composition_book", "pincher", placements=1, candidates=30, rng=3)
    b = oracle_item("composition_book", "pincher", placements=1, candidates=30, rng=3)
    assert a == b
    assert 0.0 <= a["success_fraction"] <= 1.0 and a["placements_ok"] <= a["placements"]


def test_share_of_the_achievable_by_hand():
    import math

    from graspkit.experiments.oracle import achievable_share

    oracle = {"a": {"vacuum": {"liftable": True, "placements": 6, "placements_ok": 6}},
              "b": {"vacuum": {"liftable": True, "placements": 6, "placements_ok": 4},
                    "pincher": {"liftable": False, "placements": 6, "placements_ok": 0}},
              "c": {"vacuum": {"liftable": False, "placements": 6, "placements_ok": 2}}}
    per_item = {"a": 80.0, "b": 50.0, "c": 100.0, "d": 30.0}  # d: no oracle verdict
    s = achievable_share(per_item, oracle, "vacuum")
    # mean success over a, b = 65; oracle success (6/6, 4/6) = 83.33 %; share = 65 / 83.33
    assert s["items"] == 2 and s["left_out"] == 2
    assert math.isclose(s["success"], 65.0) and math.isclose(s["oracle"], 250.0 / 3)
    assert math.isclose(s["share"], 78.0)
    none = achievable_share(per_item, oracle, "pincher")
    assert none["items"] == 0 and math.isnan(none["share"])


def test_share_of_the_achievable_against_the_better_gripper():
    import math

    from graspkit.experiments.oracle import achievable_share

    oracle = {"a": {"vacuum": {"liftable": True, "placements": 6, "placements_ok": 3},
                    "pincher": {"liftable": True, "placements": 6, "placements_ok": 6}},
              "b": {"vacuum": {"liftable": False, "placements": 6, "placements_ok": 0},
                    "pincher": {"liftable": True, "placements": 6, "placements_ok": 3}},
              "c": {"vacuum": {"liftable": False, "placements": 6, "placements_ok": 0},
                    "pincher": {"liftable": False, "placements": 6, "placements_ok": 0}}}
    per_item = {"a": 90.0, "b": 30.0, "c": 100.0}
    s = achievable_share(per_item, oracle, "best")
    # a's ceiling is the Pincher's 100 %, b's the Pincher's 50 %, c counts nowhere
    assert s["items"] == 2 and s["left_out"] == 1
    assert math.isclose(s["oracle"], 75.0) and math.isclose(s["share"], 100.0 * 60.0 / 75.0)
    assert achievable_share(per_item, oracle, "vacuum")["items"] == 1
