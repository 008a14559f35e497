"""Failure reasons: every detail code has a thesis category, a short name and a message."""

from __future__ import annotations

import string

import pytest

from graspkit.evaluate import reasons as R


def test_every_code_has_a_category_of_the_thesis_and_a_short_name():
    assert set(R.DETAILS) == set(R.SHORT)
    for code, (category, template) in R.DETAILS.items():
        assert category in R.REASONS or (code == R.OK and category == "")
        assert R.reason_of(code) == category and R.short_text(code) == R.SHORT[code]
        assert template and R.SHORT[code]
    assert len(set(R.SHORT.values())) == len(R.SHORT)  # counting by kind never merges two kinds


def test_code_ranges_separate_suction_fingers_and_trials():
    suction = [c for n, c in vars(R).items() if n.startswith("S_")]
    fingers = [c for n, c in vars(R).items() if n.startswith("P_")]
    assert all(10 <= c < 30 for c in suction) and all(30 <= c < 50 for c in fingers)
    assert R.reason_of(R.T_NOT_FOUND) == R.GRASP_NOT_FOUND and R.reason_of(R.T_NOT_REACHABLE) == R.NOT_REACHABLE
    assert R.reason_of(R.S_POROUS) == R.TEXTURE and R.reason_of(R.P_SLIP) == R.SLIP


def test_detail_text_fills_values_and_marks_missing_ones():
    assert R.detail_text(R.S_PULL, {"vacuum_n": 12.34, "pull_n": 20.0}) == \
        "vacuum force 12.3 N is below the pull 20.0 N"
    assert R.detail_text(R.P_COLLIDE, {}) == "a finger hits ? on the approach"
    text = R.detail_text(R.S_PULL, {})  # float formats with nothing to fill
    assert "?" in text and "{" not in text
    for code, (_, template) in R.DETAILS.items():  # every template is a valid format string
        list(string.Formatter().parse(template))


def test_unknown_codes_raise():
    with pytest.raises(KeyError):
        R.reason_of(999)
