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
