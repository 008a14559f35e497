"""Pick policies: the compared set, names, and what a bare name or Picker becomes."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.errors import ModelFileError
from graspkit.experiments.policies import (CAUTIOUS, CloudPolicy, PickerPolicy, as_policy, default_policies,
                                           gripper_of, policy_name)
from graspkit.grasp import Grasps
from graspkit.strategy import Picker


def test_a_name_becomes_a_cloud_policy_with_its_gripper_and_a_picker_a_picker_policy():
    assert as_policy("clutter").gripper == "vacuum" and as_policy("cna").gripper == "vacuum"
    assert as_policy("haf").gripper == "pincher" and isinstance(as_policy("haf"), CloudPolicy)
    p = as_policy(Picker(rng=0))
    assert isinstance(p, PickerPolicy) and policy_name(p) == "picker"
    same = CloudPolicy("haf", "pincher")
    assert as_policy(same) is same


def test_policy_name_falls_back_to_the_type():
    class Anonymous:
        pass

    assert policy_name(Anonymous()) == "Anonymous"
    assert policy_name(CloudPolicy("clutter", "vacuum")) == "clutter:vacuum"


def test_gripper_of_prefers_the_per_grasp_gripper():
    poses = np.repeat(np.eye(4)[None], 2, axis=0)
    mixed = Grasps(poses, np.array([1.0, 0.5]), method="clutter", gripper="vacuum",
                   meta={"gripper": np.array(["pincher", "vacuum"], dtype=object)})
    assert gripper_of(mixed, 0) == "pincher" and gripper_of(mixed, 1) == "vacuum"
    plain = Grasps(poses, np.array([1.0, 0.5]), method="cna", gripper="vacuum")
    assert gripper_of(plain) == "vacuum"


def test_default_policies_are_the_compared_set_with_the_cautious_weights():
    pols = default_policies(include_agile=False, include_selector=False)
    names = [policy_name(p) for p in pols]
    assert names[0] == "thesis: picker+table4.7" and len(set(names)) == len(names)
    assert "haf:pincher" in names and "agile:pincher" not in names
    clouds = [p for p in pols if isinstance(p, CloudPolicy)]
    assert clouds and all(p.cautious == CAUTIOUS for p in clouds)
    with_agile = [policy_name(p) for p in default_policies(include_selector=False)]
    assert "agile:pincher" in with_agile and len(with_agile) == len(names) + 1


def test_the_learned_selector_policy_or_why_it_is_skipped(monkeypatch):
    pols = default_policies(include_agile=False, include_selector=True)
    selector = next(p for p in pols if policy_name(p) == "learned selector")
    assert isinstance(selector, PickerPolicy) and selector.picker.selector is not None  # the shipped model

    from graspkit.strategy import selector as selector_module

    def missing(*args, **kwargs):
        raise ModelFileError("selector.npz not found")

    monkeypatch.setattr(selector_module.LearnedSelector, "load", classmethod(lambda cls, *a, **k: missing()))
    pols = default_policies(include_agile=False, include_selector=True)
    skipped = next(p for p in pols if policy_name(p) == "learned selector")
    assert not isinstance(skipped, PickerPolicy)
    with pytest.raises(ModelFileError, match="no trained selector.*selector.npz not found"):
        skipped.plan(None, None, np.random.default_rng(0))


def test_clutter_policies_are_the_dense_clutter_comparison():
    from graspkit.experiments.policies import clutter_policies

    names = [policy_name(p) for p in clutter_policies()]
    assert names == ["clutter:vacuum", "clutter:wide", "clutter:vacuum+wide", "clutter:default", "haf:wide",
                     "agile:pincher"]
    assert "agile:pincher" not in [policy_name(p) for p in clutter_policies(include_agile=False)]
    assert clutter_policies()[3].gripper is None  # the planner's default pair
