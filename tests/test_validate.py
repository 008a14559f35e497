"""Shared validators: rng seeds, the up vector and numeric ranges."""

import numpy as np
import pytest

from graspkit import plan_grasps
from graspkit._validate import as_rng, check_in_range, check_int, check_positive, check_up
from graspkit.errors import InvalidParameterError


def test_as_rng_seed_is_reproducible_and_generator_passes_through():
    assert as_rng(7).random() == np.random.default_rng(7).random()
    assert as_rng(np.int64(7)).random() == np.random.default_rng(7).random()
    g = np.random.default_rng(1)
    assert as_rng(g) is g
    assert isinstance(as_rng(None), np.random.Generator)


@pytest.mark.parametrize("bad", [-1, True, False, 1.5, "3", [1], np.bool_(True)])
def test_as_rng_rejects_bad_seeds_naming_the_value(bad):
    with pytest.raises(InvalidParameterError, match="rng") as exc:
        as_rng(bad)
    assert repr(bad) in str(exc.value)


def test_plan_grasps_negative_seed_is_a_parameter_error_not_numpy():
    pts = np.random.default_rng(0).normal(size=(200, 3)) * 0.02
    with pytest.raises(InvalidParameterError, match="-1"):
        plan_grasps(pts, "centroid", rng=-1)


def test_check_up_normalises_and_rejects():
    np.testing.assert_allclose(check_up((0, 0, 2)), [0, 0, 1])
    for bad in [(0, 0, 0), (1, 2), (np.nan, 0, 1), "up"]:
        with pytest.raises(InvalidParameterError, match="up must be"):
            check_up(bad)


def test_check_positive_and_zero():
    assert check_positive("r", 0.5, "m") == 0.5
    assert check_positive("r", 0, allow_zero=True) == 0.0
    for bad in [0, -1.0, np.inf, np.nan, True, "1", None]:
        with pytest.raises(InvalidParameterError, match=r"r must be finite and > 0 m"):
            check_positive("r", bad, "m")
    with pytest.raises(InvalidParameterError, match=">= 0"):
        check_positive("r", -1e-9, allow_zero=True)


def test_check_int_and_range():
    assert check_int("k", np.int32(3), 1) == 3
    for bad in [0, 2.0, True, "3"]:
        with pytest.raises(InvalidParameterError, match="k must be an integer >= 1"):
            check_int("k", bad, 1)
    assert check_in_range("f", 0.25, 0.0, 1.0) == 0.25
    for bad in [-0.1, 1.1, True, "0.5"]:
        with pytest.raises(InvalidParameterError, match=r"f must be in \[0.0, 1.0\]"):
            check_in_range("f", bad, 0.0, 1.0)


# -- the keyword router ---------------------------------------------------------------------------
from dataclasses import dataclass

from graspkit._validate import route_params


@dataclass(frozen=True)
class _A:
    x: float = 1.0
    shared: int = 0


@dataclass(frozen=True)
class _B:
    y: float = 2.0
    shared: int = 0


def test_route_params_routes_flat_fields_and_stage_objects():
    stages, rest = route_params({"x": 3.0, "y": 4.0, "tag": "t"}, {"a": _A, "b": _B}, owner="T",
                                owners={"shared": "b"}, extra=("tag",))
    assert stages == {"a": _A(x=3.0), "b": _B(y=4.0)} and rest == {"tag": "t"}
    stages, _ = route_params({"a": _A(x=5.0), "shared": 7}, {"a": _A, "b": _B}, owner="T", owners={"shared": "b"})
    assert stages["a"] == _A(x=5.0) and stages["b"].shared == 7
    # a flat field next to its stage object is applied on top of it
    stages, _ = route_params({"a": _A(x=5.0, shared=1), "x": 6.0}, {"a": _A, "b": _B}, owner="T",
                             owners={"shared": "b"})
    assert stages["a"] == _A(x=6.0, shared=1)
    base = {"a": _A(x=9.0), "b": _B()}
    stages, _ = route_params({}, {"a": _A, "b": _B}, owner="T", base=base)
    assert stages["a"] is base["a"]


def test_route_params_rejects_unknown_ambiguous_and_wrong_stage_objects():
    with pytest.raises(InvalidParameterError, match=r"unknown T parameter 'z'; valid: a, b, shared, x, y"):
        route_params({"z": 1}, {"a": _A, "b": _B}, owner="T")
    with pytest.raises(InvalidParameterError, match=r"'shared' is ambiguous \(a field of a, b\)"):
        route_params({"shared": 1}, {"a": _A, "b": _B}, owner="T")
    with pytest.raises(InvalidParameterError, match="a= must be a _A, got _B"):
        route_params({"a": _B()}, {"a": _A, "b": _B}, owner="T")


def test_every_planner_rejects_an_unknown_keyword():
    from graspkit.agile.params import split_params as agile_split
    from graspkit.cna.params import CNAParams
    from graspkit.haf.params import split_params as haf_split

    pts = np.random.default_rng(0).normal(size=(200, 3)) * 0.02
    with pytest.raises(InvalidParameterError, match="unknown centroid parameter"):
        plan_grasps(pts, "centroid", foo=1)
    with pytest.raises(InvalidParameterError, match="unknown CNA parameter 'foo'"):
        CNAParams.from_kwargs(foo=1)
    with pytest.raises(InvalidParameterError, match="unknown HAF parameter 'foo'"):
        haf_split({"foo": 1})
    with pytest.raises(InvalidParameterError, match="unknown AGILE parameter 'foo'"):
        agile_split({"foo": 1})
