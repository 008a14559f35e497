"""HAF training windows as independent, seeded tasks: one scene (render and labelling) per task.

:func:`task_windows` gives what :func:`graspkit.training.haf_windows.collect_windows` gives, but
every scene draws from its own seed, ``SeedSequence.spawn`` of the run's, so the scenes run on
any executor of :func:`graspkit.parallel.run_tasks` (this process, local processes, a Dask
cluster) and the windows are the same on all of them.  A task renders its scene
(:func:`~graspkit.training.haf_windows.scene_episode`, or a synthetic one), labels every tested
window for every gripper and draws the negatives kept
(:func:`~graspkit.training.haf_windows.cloud_windows`); the parameters every task reads travel
once per worker, and each worker reads the item meshes from the package data once.

Each scene's seed gives four generators (:func:`graspkit.parallel.task_rngs`): the scene and
render, the robot imprecision of its labels, the negatives kept and the imprecision of the labels
of the detection test on the held-out scenes.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ..grippers import GripperSpec, get_gripper
from ..haf.params import HAFDetectParams, HAFGridParams
from ..parallel import run_tasks, task_rngs, task_seeds
from .haf_windows import (Episode, WindowSet, cloud_windows, episode_pools, geometric_labeller, outcome_labeller,
                          scene_episode, synthetic_episode)

__all__ = ["scene_tasks", "scene_windows", "task_windows"]

_ROBUST = {"robust_trials": 6, "robust_min_rate": 0.34}


def scene_windows(shared: dict[str, Any], task: tuple[int, np.random.SeedSequence]) -> dict[str, Any] | None:
    """One task: scene ``s`` rendered, its windows labelled and kept (the unit of :func:`task_windows`).

    Parameters
    ----------
    shared : dict
        ``labels`` ("outcome" or "geometric"), ``specs`` (GripperSpec list), ``pools``
        (:func:`~graspkit.training.haf_windows.episode_pools`), ``neg_per_cloud``, ``grid_params``,
        ``det_params``.
    task : (int, SeedSequence)
        Scene index and its seed.

    Returns
    -------
    dict or None
        ``group``, ``split``, ``info``, ``windows`` (``{gripper: (lattices (M, 225) float32,
        labels (M,) bool, windows tested, positive windows)}``) and, for a test scene, ``points``
        (N, 3), ``scene`` (:meth:`graspkit.scene.Scene.to_dict`: a scene holds ray engines that do
        not pickle) and ``k`` (the target's index); ``task_s``, the task's own time (s).  None when
        no target was rendered.
    """
    t0 = time.perf_counter()
    s, seed = task
    g_scene, g_label, g_keep, _ = task_rngs(seed, 4)
    dp = shared["det_params"]
    if shared["labels"] == "outcome":
        got = scene_episode(s, g_scene, g_label, shared["pools"], **_ROBUST)
        if got is None:
            return None
        ep, scene, k = got
    else:
        ep, scene, k = synthetic_episode(s, g_scene, geometric_labeller(dp)), None, -1
    wins = cloud_windows(ep, shared["specs"], g_keep, cloud=0, neg_per_cloud=shared["neg_per_cloud"],
                         grid_params=shared["grid_params"], det_params=dp)
    out: dict[str, Any] = {"group": ep.group, "split": ep.split, "info": ep.info,
                           "windows": {name: (ws.lattices, ws.labels, tested, positive)
                                       for name, (ws, tested, positive) in wins.items()}}
    if ep.split == "test":
        out.update(points=ep.points, scene=None if scene is None else scene.to_dict(), k=k)
    out["task_s"] = time.perf_counter() - t0
    return out


def _test_episode(res: dict[str, Any], seed: np.random.SeedSequence, dp: HAFDetectParams) -> Episode:
    if res["scene"] is None:
        lab = geometric_labeller(dp)
    else:
        from ..scene import Scene

        lab = outcome_labeller(Scene.from_dict(res["scene"]), res["k"], task_rngs(seed, 4)[3], **_ROBUST)
    return Episode(res["points"], lab, res["group"], res["split"], dict(res["info"]))


def scene_tasks(n_scenes: int, grippers: Sequence[str | GripperSpec], seed: int | np.random.SeedSequence, *,
                labels: str = "outcome", neg_per_cloud: int = 500, grid_params: HAFGridParams | None = None,
                det_params: HAFDetectParams | None = None) -> tuple[list[tuple[int, np.random.SeedSequence]], dict]:
    """The tasks ``(s, seed of scene s)`` and the shared input of :func:`scene_windows` (see :func:`task_windows`)."""
    if labels not in ("outcome", "geometric"):
        raise InvalidParameterError(f"labels must be 'outcome' or 'geometric', got {labels!r}")
    shared = {"labels": labels, "specs": [get_gripper(x) for x in grippers],
              "pools": episode_pools() if labels == "outcome" else None, "neg_per_cloud": int(neg_per_cloud),
              "grid_params": grid_params or HAFGridParams(), "det_params": det_params or HAFDetectParams()}
    return list(enumerate(task_seeds(seed, n_scenes))), shared


def task_windows(
    n_scenes: int,
    grippers: Sequence[str | GripperSpec],
    seed: int | np.random.SeedSequence,
    *,
    labels: str = "outcome",
    neg_per_cloud: int = 500,
    grid_params: HAFGridParams | None = None,
    det_params: HAFDetectParams | None = None,
    workers: int = 1,
    scheduler: Any = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, WindowSet], list[Episode]]:
    """Labelled windows of ``n_scenes`` independent scenes, and the test episodes.

    The same result as :func:`~graspkit.training.haf_windows.collect_windows` of
    :func:`~graspkit.training.haf_windows.scene_episodes` (``labels="outcome"``) or
    :func:`~graspkit.training.haf_windows.synthetic_episodes` (``"geometric"``), for other draws:
    scene ``s`` draws from the ``s``-th child of ``seed`` only.  Identical for every ``workers``
    and ``scheduler`` (see :func:`graspkit.parallel.run_tasks`).

    Parameters
    ----------
    n_scenes : int
        Scenes (one HAF input cloud each).
    grippers : sequence of str or GripperSpec
    seed : int or SeedSequence
        The run's seed; scene ``s`` uses ``SeedSequence(seed).spawn(n_scenes)[s]``.
    labels : {"outcome", "geometric"}
    neg_per_cloud : int
        Negative windows kept per cloud (hard ones and as many random ones).
    workers, scheduler :
        The executor (:func:`graspkit.parallel.run_tasks`).
    progress : callable, optional
        ``progress(message)`` every tenth finished scene.

    Returns
    -------
    sets : dict of str to WindowSet
        Per gripper; ``info`` as :func:`~graspkit.training.haf_windows.collect_windows` gives it.
    tests : list of Episode
        The test scenes, labelled by their own seeds.
    """
    tasks, shared = scene_tasks(n_scenes, grippers, seed, labels=labels, neg_per_cloud=neg_per_cloud,
                                grid_params=grid_params, det_params=det_params)
    seeds = [t[1] for t in tasks]
    specs, dp = shared["specs"], shared["det_params"]
    count = [0]

    def tick(i: int, res: Any) -> None:
        count[0] += 1
        if progress is not None and (count[0] % 10 == 0 or count[0] == len(seeds)):
            progress(f"{count[0]}/{len(seeds)} scenes rendered and labelled")

    results = run_tasks(scene_windows, tasks, shared=shared, workers=workers, scheduler=scheduler,
                        on_done=tick)
    out: dict[str, list[WindowSet]] = {sp.name: [] for sp in specs}
    totals = {sp.name: [0, 0] for sp in specs}
    split_of: dict[int, str] = {}
    tests: list[Episode] = []
    c = 0
    for seed_s, res in zip(seeds, results):  # assembly in scene order, whoever ran them
        if res is None:
            continue
        split_of[res["group"]] = res["split"]
        if res["split"] == "test":
            tests.append(_test_episode(res, seed_s, dp))
        for name, (lat, lab, tested, positive) in res["windows"].items():
            out[name].append(WindowSet(lat, lab, np.full(len(lab), res["group"]), np.full(len(lab), c)))
            totals[name][0] += tested
            totals[name][1] += positive
        c += 1
    sets = {}
    for sp in specs:
        ws = WindowSet.concatenate(out[sp.name])
        ws.info = {"clouds": len(split_of), "windows_tested": totals[sp.name][0], "positives_all": totals[sp.name][1],
                   "negatives_kept_per_cloud": neg_per_cloud, "split_of_group": split_of}
        sets[sp.name] = ws
    return sets, tests
