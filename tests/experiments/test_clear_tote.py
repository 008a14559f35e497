"""Tote emptying (VGN protocol) on small rendered totes."""

from __future__ import annotations

import json

import pytest

from graspkit.errors import InvalidParameterError
from graspkit.evaluate import ImprecisionParams
from graspkit.strategy import Picker
from graspkit.experiments.clear_tote import clear_tote, clutter_markdown
from graspkit.experiments.policies import CloudPolicy, PickerPolicy


def test_clear_tote_protocol_is_consistent() -> None:
    res = clear_tote("clutter", 3, rounds=1, rng=0)
    assert res.policy == "clutter:vacuum"
    assert 1 <= res.attempts <= 2 * 3 + 2
    assert len(res.cleared) == 1 and 0 <= res.cleared[0] <= 3
    assert sum(r.success for r in res.records) == res.cleared[0]
    assert res.round_end[0] in ("empty", "no grasp", "3 failures", "attempt limit")
    if res.round_end[0] == "empty":
        assert res.cleared[0] == 3
    if res.round_end[0] == "3 failures":
        assert not any(r.success for r in res.records[-3:])
    # a success is never followed by the same item again
    done = [r.item for r in res.records if r.success]
    assert len(done) == len(set(done))
    assert 0.0 <= res.percent_cleared <= 100.0
    assert res.percent_cleared == pytest.approx(100.0 * res.cleared[0] / 3)
    doc = json.loads(res.to_json())
    assert doc["attempts"] == res.attempts and len(doc["records"]) == res.attempts
    md = res.to_markdown()
    assert "clutter:vacuum" in md and md.count("\n") == 3


def test_same_seed_same_totes_and_outcomes() -> None:
    pool = ["expo_eraser", "crayons", "composition_book", "windex"]
    a = clear_tote(CloudPolicy("clutter", "vacuum"), 2, rounds=1, rng=5, imprecision=ImprecisionParams(0.0, 0.0),
                   pool=pool)
    b = clear_tote(CloudPolicy("clutter", "vacuum"), 2, rounds=1, rng=5, imprecision=ImprecisionParams(0.0, 0.0),
                   pool=pool)
    assert a.records and set(r.item for r in a.records) <= set(pool) | {""}
    assert [(r.item, r.success) for r in a.records] == [(r.item, r.success) for r in b.records]


def test_picker_policy_on_the_most_visible_segment() -> None:
    res = clear_tote(PickerPolicy(Picker(rng=0), name="thesis"), 3, rounds=1, rng=2)
    assert res.policy == "thesis" and res.attempts >= 1
    assert all(r.gripper in ("vacuum", "pincher", "") for r in res.records)


def test_missing_model_is_reported_as_skipped() -> None:
    res = clear_tote(CloudPolicy("no_such_planner", "pincher"), 3, rounds=1, rng=0)
    assert res.skipped and res.attempts == 0
    assert "skipped" in clutter_markdown([res])


def test_seeded_two_tote_clutter_run_with_a_range_of_items() -> None:
    from graspkit.experiments.clear_tote import dense_clutter

    pol = CloudPolicy("clutter", ("vacuum", "wide"), {"planners": ("cna", "topdown")})
    assert pol.name == "clutter[cna+topdown]:vacuum+wide"
    res = clear_tote(pol, (3, 4), rounds=2, rng=1, max_failures=2)
    assert len(res.items) == 2 and all(3 <= n <= 4 for n in res.items)
    assert 0 <= sum(res.cleared) <= sum(res.items) and sum(r.success for r in res.records) == sum(res.cleared)
    assert res.percent_cleared == pytest.approx(100.0 * sum(res.cleared) / sum(res.items))
    assert set(res.round_end) <= {"empty", "no grasp", "2 failures", "attempt limit"}
    assert sum(res.reason_counts().values()) == res.attempts - sum(res.cleared)
    assert set(res.gripper_counts()) <= {"vacuum", "wide"}
    assert all(r.planner_s > 0 for r in res.records)
    assert "3-4" in res.to_markdown()
    # clutter mode never aims at the tote: every executed grasp touches an item
    assert all(r.item for r in res.records if r.reason != "grasp not found")
    assert sum(res.cleared) >= 3
    # every policy sees the same totes: the item counts come from the scene stream
    other = clear_tote(CloudPolicy("clutter", ("vacuum",), {"planners": ("topdown",)}), (3, 4), rounds=2, rng=1,
                       max_failures=2)
    assert other.items == res.items
    with pytest.raises(InvalidParameterError, match="n_items"):
        clear_tote(pol, (4, 3), rounds=1)
    with pytest.raises(InvalidParameterError, match="max_failures"):
        clear_tote(pol, 3, rounds=1, max_failures=0)
    assert callable(dense_clutter)
