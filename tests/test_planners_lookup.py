"""Looking planners up by name in the registry."""

from __future__ import annotations

import pytest

from graspkit import planners
from graspkit.planners import get_planner, planner_names
from graspkit.errors import UnknownMethodError


def test_planner_names_are_the_registered_ones_in_order():
    names = planner_names()
    assert names[:4] == ["centroid", "cna", "haf", "agile"] and "clutter" in names
    assert set(planners.available_planners()) <= set(names)


def test_get_planner_returns_the_registered_function():
    from graspkit.baseline import plan_centroid

    assert get_planner("centroid") is plan_centroid
    assert get_planner("CENTROID") is plan_centroid


def test_unknown_names_raise_and_name_the_known_ones():
    with pytest.raises(UnknownMethodError, match="'nosuch'.*known: \\[.*'cna'"):
        get_planner("nosuch")
