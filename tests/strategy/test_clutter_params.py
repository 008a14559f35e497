"""Clutter mode's parameters (graspkit.strategy.clutter_params)."""

import pytest

from graspkit.errors import InvalidParameterError
from graspkit.strategy.clutter_params import CLUTTER_PLANNERS, ClutterParams
from graspkit.workspace import Tote


def test_tote_is_the_workspace_type_built_from_the_fields():
    p = ClutterParams(tote_origin=(0.1, 0.0, 0.2), tote_size=(0.5, 0.3, 0.2), tote_east=(0.0, 2.0, 0.0))
    assert isinstance(p.tote, Tote)
    assert p.tote.origin == (0.1, 0.0, 0.2) and p.tote.inner_size == (0.5, 0.3, 0.2) and p.tote.east == (0.0, 1.0, 0.0)


def test_from_kwargs_and_validation_name_the_bad_value():
    assert ClutterParams.from_kwargs(planners=("cna",)).planners == ("cna",)
    with pytest.raises(InvalidParameterError, match="unknown clutter parameter"):
        ClutterParams.from_kwargs(bogus=1)
    with pytest.raises(InvalidParameterError, match="planners"):
        ClutterParams(planners=("nope",))
    with pytest.raises(InvalidParameterError, match="tote_size"):
        ClutterParams(tote_size=(0.5, 0.0, 0.2))
    assert set(CLUTTER_PLANNERS) == {"cna", "topdown", "haf", "agile"}
