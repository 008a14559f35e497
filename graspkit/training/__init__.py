"""Training of the learned models shipped with graspkit, and the data they learn from.

The planner packages hold inference only; everything that fits their models lives here, above
the simulator it learns from (:mod:`graspkit.scene`, :mod:`graspkit.evaluate`):

* :mod:`.data`: rendered training scenes, candidate grasps, outcome-model labels, height grids;
* :mod:`.haf_windows` and :mod:`.haf`: labelled HAF windows, feature selection, SVMs, files
  (``graspkit train haf``);
* :mod:`.haf_analysis`: the oracle ceiling of HAF on the simulator's own labels;
* :mod:`.agile`: AGILE's antipodal-labelled hands and SVMs (``graspkit train agile``);
* :mod:`.selector`: the learned planner selector (``graspkit train selector``);
* :mod:`.haf_tasks` and :mod:`.agile_tasks`: the HAF and AGILE training scenes as independent,
  seeded tasks for :func:`graspkit.parallel.run_tasks` (``--workers``, ``--scheduler``).

Names load lazily, so importing this package stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    **{name: ".data" for name in (
        "TrainingScene", "sample_scenes", "scene_world", "label_grasps", "outcome_batch", "label_topdown",
        "topdown_poses", "topdown_heights", "sample_topdown_candidates", "sample_hand_candidates", "height_grid")},
    **{name: ".haf_windows" for name in (
        "WindowSet", "Episode", "geometric_labels", "windows_from_cloud", "synthetic_episodes", "synthetic_episode",
        "scene_episodes", "scene_episode", "episode_pools", "outcome_labeller", "geometric_labeller", "cloud_windows",
        "collect_windows", "balance")},
    "detection_scores": ".haf", "train_haf": ".haf", "top1_precision": ".haf",
    "oracle_ceiling": ".haf_analysis",
    "scene_tasks": ".haf_tasks", "scene_windows": ".haf_tasks", "task_windows": ".haf_tasks",
    "scene_hand_task": ".agile_tasks", "task_hand_datasets": ".agile_tasks",
    "look_at": ".agile", "training_clouds": ".agile", "training_cloud": ".agile", "scene_hands": ".agile",
    "hand_dataset": ".agile", "train_agile": ".agile",
    "SelectorData": ".selector", "selector_row": ".selector", "collect_selector_data": ".selector", "evaluate_selector": ".selector",
    "train_selector": ".selector",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'graspkit.training' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
