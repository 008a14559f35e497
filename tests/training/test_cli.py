"""``graspkit train``: the shipped sidecars' commands are commands of this parser."""

from __future__ import annotations

import argparse
import json
import shlex

import pytest

from graspkit._cli_util import package_data_dir
from graspkit.training.cli import register


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="graspkit")
    register(parser.add_subparsers(dest="command"))
    return parser


@pytest.mark.parametrize("sidecar", ["haf_svm_pincher.json", "agile_svm_pincher.json", "selector.json"])
def test_the_shipped_models_name_a_command_that_parses_to_their_settings(sidecar):
    doc = json.loads((package_data_dir() / sidecar).read_text())
    words = shlex.split(doc["command"])
    assert words[:2] == ["graspkit", "train"]
    args = _parser().parse_args(words[1:])
    assert args.command == "train" and args.train_command == sidecar.split("_")[0].split(".")[0]
    assert callable(args.func)
    if "seed" in doc:
        assert args.seed == doc["seed"]


def test_defaults_are_those_of_the_shipped_runs():
    p = _parser()
    haf = p.parse_args(["train", "haf"])
    assert (haf.scenes, haf.labels, haf.grippers, haf.select) == (150, "outcome", ["pincher", "wide"], 300)
    agile = p.parse_args(["train", "agile"])
    assert (agile.scenes, agile.samples, agile.grippers) == (150, 500, ["pincher", "agile"])
    sel = p.parse_args(["train", "selector"])
    assert sel.attempts == 6 and sel.out is None and sel.C is None
