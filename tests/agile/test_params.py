"""Stage parameters and their distribution over the stages."""

from __future__ import annotations

import pytest

from graspkit.agile.params import (CandidateParams, DetectParams, FrameParams, HandleParams, split_params)
from graspkit.errors import InvalidParameterError


def test_split_params_routes_names_to_their_stage() -> None:
    (fp, cp, ap, dsp, hp, dp), rest = split_params(
        {"radius": 0.02, "num_orientations": 4, "min_viable": 3, "image_size": 32, "cell_size": 8,
         "min_inliers": 5, "max_approach_angle_deg": 80.0, "num_samples": 10})
    assert fp.radius == 0.02 and cp.num_orientations == 4 and ap.min_viable == 3
    assert dsp.image_size == 32 and hp.min_inliers == 5
    assert dp.max_approach_angle_deg == 80.0 and hp.max_approach_angle_deg == HandleParams().max_approach_angle_deg
    assert dp.num_samples == 10 and rest == {}


def test_unknown_names_raise_naming_the_valid_ones() -> None:
    with pytest.raises(InvalidParameterError, match=r"unknown AGILE parameter 'bogus'; valid: .*radius"):
        split_params({"radius": 0.02, "bogus": 1})


def test_a_flat_field_next_to_its_stage_object_is_applied_not_dropped() -> None:
    (fp, *_), _ = split_params({"frames": FrameParams(), "radius": 0.05})
    assert fp.radius == 0.05
    (fp, *_), _ = split_params({"frames": FrameParams(radius=0.03, max_neighbours=50)})
    assert fp.radius == 0.03 and fp.max_neighbours == 50


def test_whole_stage_objects_are_accepted_and_checked() -> None:
    (fp, *_), _ = split_params({"frames": FrameParams(radius=0.03)})
    assert fp.radius == 0.03
    with pytest.raises(InvalidParameterError, match="FrameParams"):
        split_params({"frames": CandidateParams()})


@pytest.mark.parametrize("cls, kw, match", [
    (CandidateParams, {"num_orientations": 0}, "num_orientations"),
    (CandidateParams, {"init_bite": -0.01}, "init_bite"),
    (DetectParams, {"num_samples": 0}, "num_samples"),
    (DetectParams, {"max_approach_angle_deg": 200.0}, "max_approach_angle_deg"),
    (DetectParams, {"voxel_size": 0.0}, "voxel_size"),
    (HandleParams, {"min_inliers": 0}, "min_inliers"),
])
def test_bad_values_name_the_parameter(cls, kw, match) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        cls(**kw)
