"""The shipped AGILE model scored on validation hands regenerated with today's hand search.

Repeats the data generation of the shipped models' command (``graspkit train agile --seed 0 --scenes
150 --grippers pincher agile --seeding sequential``: the same seed stream, scenes and split) with the
current hand search (``find_hands``), and scores the shipped SVM, not refitted, on the held-out scenes'
hands.  A change to the sampling before the descriptor shows up as a change of precision and recall
beside the sidecar's.

Run::

    python benchmarks/agile_validation.py pincher 0   # the gripper and its index in the command's --grippers
    python benchmarks/agile_validation.py agile 1

Each takes a few minutes (150 rendered scenes).
"""
import json
import sys
import time

from pathlib import Path

import numpy as np

import graspkit
from graspkit.agile.classifier import AgileModel, binary_scores
from graspkit.grippers import get_gripper
from graspkit.evaluate.trials import resolve_items
from graspkit.training.agile import _split, hand_dataset

DATA = Path(graspkit.__file__).resolve().parent / "data"


def main(gripper: str, k: int) -> dict:
    side = json.loads((DATA / f"agile_svm_{gripper}.json").read_text())
    spec = get_gripper(gripper)
    items = resolve_items("compatible", spec) if gripper == "pincher" else "all"
    g = np.random.default_rng([0, k])
    t = time.perf_counter()
    data = hand_dataset(150, gripper, rng=g, items=items, num_samples=500, max_per_scene=150)
    va = _split(data["groups"], 0.25, g)
    model = AgileModel.load(DATA / f"agile_svm_{gripper}.npz")
    pred = model.decision_function(data["x"][va]) > 0
    sc = binary_scores(data["y"][va], pred)
    return {"gripper": gripper, "now": {key: float(v) for key, v in sc.items()}, "shipped": side["validation"],
            "hands": int(len(data["y"])), "validation_hands": int(va.sum()), "s": time.perf_counter() - t}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], int(sys.argv[2]))))
