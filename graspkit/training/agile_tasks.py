"""AGILE's training hands as independent, seeded tasks: one training cloud (scene) per task.

:func:`task_hand_datasets` gives, per gripper, what :func:`graspkit.training.agile.hand_dataset`
gives, but every scene draws from its own seed (``SeedSequence.spawn`` of the gripper's), so the
scenes of all grippers run as one batch on any executor of :func:`graspkit.parallel.run_tasks`
with the same result.  A task renders its scene from four views
(:func:`~graspkit.training.agile.training_cloud`), searches and labels hands and keeps a balanced
subset (:func:`~graspkit.training.agile.scene_hands`).
"""

from __future__ import annotations

import base64
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ..parallel import run_tasks, task_seeds
from .agile import scene_hands, training_cloud

__all__ = ["scene_hand_task", "task_hand_datasets"]


def scene_hand_task(shared: dict[str, Any], task: tuple[int, int, np.random.SeedSequence]) -> dict[str, Any] | None:
    """One task: gripper ``k``'s scene ``s``, its hands kept (the unit of :func:`task_hand_datasets`).

    Parameters
    ----------
    shared : dict
        ``grippers``: per gripper ``(GripperSpec, item names)``; ``num_samples``, ``max_per_scene``.
    task : (int, int, SeedSequence)
        Gripper index, scene index and the scene's seed.

    Returns
    -------
    dict or None
        ``name`` (target item), ``x`` (M, F) float32, ``y`` (M,) bool, ``counts`` (4,) int; None
        when the target showed too few points.
    """
    k, _, seed = task
    spec, names = shared["grippers"][k]
    g = np.random.default_rng(seed)
    got = training_cloud(names, g)
    if got is None:
        return None
    cloud, name = got
    x, y, counts = scene_hands(cloud, spec, g, num_samples=shared["num_samples"], max_per_scene=shared["max_per_scene"])
    return {"name": name, "x": np.asarray(x, np.float32), "y": np.asarray(y, bool), "counts": counts.astype(np.int64)}


def _encode(res: dict[str, Any] | None) -> Any:
    """A task's result as a JSON value (arrays as base64 of their bytes) for the journal."""
    if res is None:
        return None
    x = res["x"]
    return {"name": res["name"], "shape": list(x.shape), "x": base64.b64encode(x.tobytes()).decode(),
            "y": res["y"].tolist(), "counts": res["counts"].tolist()}


def _decode(doc: Any) -> dict[str, Any] | None:
    if doc is None:
        return None
    x = np.frombuffer(base64.b64decode(doc["x"]), dtype=np.float32).reshape(doc["shape"]).copy()
    return {"name": doc["name"], "x": x, "y": np.asarray(doc["y"], bool), "counts": np.asarray(doc["counts"], np.int64)}


def task_hand_datasets(
    grippers: Sequence[tuple[Any, Sequence[str]]],
    n_scenes: int,
    seeds: Sequence[int | np.random.SeedSequence],
    *,
    num_samples: int = 300,
    max_per_scene: int = 300,
    workers: int = 1,
    scheduler: Any = None,
    journal: Any = None,
    resume: bool = False,
    fingerprint: str = "",
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Hand datasets of every gripper from ``n_scenes`` independent scenes each, in one batch of tasks.

    Parameters
    ----------
    grippers : sequence of (GripperSpec, list of str)
        Each gripper with the items its scenes draw from.
    n_scenes : int
        Scenes per gripper.
    seeds : sequence of int or SeedSequence
        One per gripper; its scene ``s`` uses ``SeedSequence(seed).spawn(n_scenes)[s]``.
    num_samples, max_per_scene : int
        As in :func:`graspkit.training.agile.hand_dataset`.
    workers, scheduler, journal, resume, fingerprint :
        The executor and the journal of finished scenes (:func:`graspkit.parallel.run_tasks`).
    progress : callable, optional
        ``progress(message)`` every tenth finished scene.

    Returns
    -------
    list of dict
        Per gripper, the dict of :func:`~graspkit.training.agile.hand_dataset` (scenes numbered in
        order among those with a cloud).  The same for every executor.
    """
    if len(seeds) != len(grippers):
        raise InvalidParameterError(f"seeds must hold one seed per gripper ({len(grippers)}), got {len(seeds)}")
    tasks = [(k, s, ss) for k, seed in enumerate(seeds) for s, ss in enumerate(task_seeds(seed, n_scenes))]
    shared = {"grippers": [(spec, list(names)) for spec, names in grippers], "num_samples": int(num_samples),
              "max_per_scene": int(max_per_scene)}
    count = [0]

    def tick(i: int, res: Any) -> None:
        count[0] += 1
        if progress is not None and (count[0] % 10 == 0 or count[0] == len(tasks)):
            progress(f"{count[0]}/{len(tasks)} AGILE training scenes rendered and labelled")

    results = run_tasks(scene_hand_task, tasks, shared=shared, keys=[f"{k}/{s}" for k, s, _ in tasks],
                        workers=workers, scheduler=scheduler, journal=journal, resume=resume,
                        fingerprint=fingerprint, encode=_encode, decode=_decode, on_done=tick)
    out = []
    for k, (spec, _) in enumerate(grippers):
        mine = [r for (kk, _, _), r in zip(tasks, results) if kk == k and r is not None]
        kept = [(s, r) for s, r in enumerate(mine) if len(r["y"])]
        if not kept:
            raise InvalidParameterError(f"no hand was found on any training scene of the {spec.name} gripper")
        totals = np.sum([r["counts"] for r in mine], axis=0)
        out.append({"x": np.concatenate([r["x"] for _, r in kept]), "y": np.concatenate([r["y"] for _, r in kept]),
                    "groups": np.concatenate([np.full(len(r["y"]), s) for s, r in kept]),
                    "counts": {"candidates": int(totals[0]), "full_antipodal": int(totals[1]),
                               "half_antipodal": int(totals[2]), "not_antipodal": int(totals[3])},
                    "items": sorted({r["name"] for r in mine})})
    return out
