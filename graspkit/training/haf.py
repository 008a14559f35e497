"""Training of the shipped HAF models: labelled windows, feature selection, SVMs, files.

The pipeline has four steps, and only the first one knows where labels come from:

1. **Labelled windows.**  A cloud becomes rolled height grids; every window HAF would test at
   run time (:func:`graspkit.haf.detect.evaluated_windows`) becomes a grasp pose exactly as detection
   would emit it (:func:`graspkit.haf.detect.cell_poses`), and a *labeller* says whether that
   grasp succeeds.  ``"outcome"`` labels come from the evaluation package's outcome model on
   rendered scenes (:func:`scene_episodes`); ``"geometric"`` labels from a finger-clearance test
   on the height grid itself (:func:`geometric_labels`) on synthetic table scenes
   (:func:`synthetic_episodes`).  :func:`collect_windows` turns the clouds into labelled windows;
   a window set stores each window's integral-image lattice, so any feature set can be evaluated
   on it later.
2. **Feature selection.**  A pool of ~70,000 generated candidates is ranked by F-score per
   gripper and the best ~300 distinct ones are kept (:func:`graspkit.haf.features.select_features`).
3. **Classifier.**  Per gripper, :class:`graspkit.haf.classifier.HAFClassifier` chooses the
   kernel and hyper-parameters on scenes held out from training (grouped split), refits, and is
   scored on further held-out test scenes, window by window and as a detector
   (:func:`detection_scores`: does the best grasp of a held-out cloud succeed?).
4. **Files.**  ``haf_features.npz``, ``haf_svm_<gripper>.npz`` and their ``.json`` sidecars.

References
----------
Thesis section 3.1.1 (HAF trained with an SVM, F-score feature selection).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from ..errors import GraspkitError, InvalidParameterError
from ..grippers import GripperSpec, get_gripper
from ..haf.classifier import HAFClassifier, HAFModel, binary_scores
from ..haf.detect import detect
from ..haf.features import FeatureSet, generate_pool, select_features
from ..haf.grid import height_grids
from ..haf.params import HAFDetectParams, HAFGridParams
from ..parallel import check_workers
from .haf_tasks import task_windows
from .haf_windows import Episode, WindowSet, balance, collect_windows, scene_episodes, synthetic_episodes

__all__ = ["detection_scores", "train_haf", "top1_precision"]

log = logging.getLogger(__name__)


def detection_scores(episodes: Sequence[Episode], gripper: str | GripperSpec, model: HAFModel,
                     features: FeatureSet, *, grid_params: HAFGridParams | None = None,
                     det_params: HAFDetectParams | None = None) -> dict[str, Any]:
    """Full HAF detection on held-out clouds, its grasps labelled like the training windows.

    Returns the share of clouds whose best grasp succeeds (``top1_success``, a missing grasp
    counts as failure), the same among clouds with a grasp (``top1_precision``), the share with a
    good grasp among the returned top-k (``topk_hit``), and the best grasp's success on the clouds
    where at least one tested window is a good grasp (``top1_success_graspable``: the share the
    classifier can be blamed for; on the others no top-down grasp of the grid succeeds).
    """
    spec = get_gripper(gripper)
    gp = grid_params or HAFGridParams()
    dp = det_params or HAFDetectParams()
    n = found = top1 = hit = n_graspable = top1_graspable = 0
    for ep in episodes:  # loop over held-out clouds
        n += 1
        graspable = ep.info.get("positive_windows", {}).get(spec.name, 1) > 0
        n_graspable += int(graspable)
        try:
            grids = height_grids(ep.points, gp)
        except GraspkitError:
            continue
        res = detect(grids, model, features, spec, search_area=gp.search_area, params=dp)
        g = res.grasps
        if not len(g):
            continue
        found += 1
        cells = g.meta["cell"]
        ok = np.asarray(ep.labeller(res.grids, cells[:, 0], cells[:, 1], cells[:, 2], g.poses, spec), dtype=bool)
        top1 += int(ok[0])
        top1_graspable += int(ok[0] and graspable)
        hit += int(ok.any())
    return {"clouds": n, "with_grasp": found, "top1_success": top1 / max(n, 1),
            "top1_precision": top1 / max(found, 1), "topk_hit": hit / max(n, 1),
            "graspable_clouds": n_graspable, "top1_success_graspable": top1_graspable / max(n_graspable, 1)}


def train_haf(
    out_dir: str | Path,
    *,
    seed: int = 0,
    n_scenes: int = 150,
    labels: str = "outcome",
    grippers: Sequence[str] = ("pincher", "wide"),
    pool_size: int = 70000,
    n_select: int = 300,
    max_windows: int = 6000,
    neg_per_cloud: int = 500,
    classifier: dict[str, Any] | None = None,
    episodes: Iterable[Episode] | None = None,
    seeding: str = "tasks",
    workers: int = 1,
    scheduler: Any = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Regenerate ``haf_features.npz`` and ``haf_svm_<gripper>.npz`` (+ sidecars) in ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Output folder (``graspkit/data`` to refresh the shipped files).
    seed : int
        Seeds scenes, the pool, selection and splits: the same seed gives the same files.
    n_scenes : int
        Scenes (one HAF input cloud each), shared by all grippers.
    labels : {"outcome", "geometric"}
        Label source (see the module docstring).
    pool_size, n_select : int
        Candidate pool size and number of selected features.
    max_windows : int
        Training + validation windows per gripper after balancing (SVM cost grows ~quadratically).
    neg_per_cloud : int
        Negative windows kept per cloud (all positives are kept).
    classifier : dict, optional
        Keyword arguments of :class:`HAFClassifier`.
    episodes : iterable of Episode, optional
        Use these clouds instead of generating them (step 1's source).
    seeding : {"tasks", "sequential"}
        ``"tasks"``: every scene draws from its own seed (:func:`graspkit.training.haf_tasks.task_windows`),
        so the scenes run on any executor with the same result.  ``"sequential"``: all scenes
        draw in turn from one generator, in this process (the seeding of the files shipped
        before scenes were tasks; their sidecars' ``command`` says so).
    workers, scheduler :
        Where the scenes are rendered and labelled (:func:`graspkit.parallel.run_tasks`); the
        files are the same for every choice.

    Returns
    -------
    dict
        The report written into the sidecars (scores, counts, timings).
    """
    say = progress or (lambda msg: log.info(msg))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if labels not in ("outcome", "geometric"):
        raise InvalidParameterError(f"labels must be 'outcome' or 'geometric', got {labels!r}")
    parallel = check_workers(workers) > 1 or scheduler is not None
    if seeding not in ("tasks", "sequential"):
        raise InvalidParameterError(f"seeding must be 'tasks' or 'sequential', got {seeding!r}")
    if seeding == "sequential" and parallel:
        raise InvalidParameterError(f"seeding='sequential' runs in this process only (workers=1, no scheduler), "
                                    f"got workers={workers!r}, scheduler={scheduler!r}; use seeding='tasks'")
    t_start = time.perf_counter()
    ss = np.random.SeedSequence(seed)
    kids = ss.spawn(6)  # the first five as before scenes were tasks; the sixth seeds the scene tasks
    r_scenes, r_collect, r_pool, r_select, r_balance = (np.random.default_rng(x) for x in kids[:5])
    timing: dict[str, float] = {}

    # 1) labelled windows (the only step that knows the label source)
    if episodes is None and seeding == "tasks":
        say(f"rendering {n_scenes} scenes and labelling windows with the {labels} labels (one task per scene)")
        sets, tests = task_windows(n_scenes, grippers, kids[5], labels=labels, neg_per_cloud=neg_per_cloud,
                                   workers=workers, scheduler=scheduler, progress=say)
    else:
        if episodes is None:
            say(f"rendering {n_scenes} scenes and labelling windows with the {labels} labels")
            episodes = (scene_episodes(n_scenes, r_scenes) if labels == "outcome"
                        else synthetic_episodes(n_scenes, r_scenes))
        sets, tests = collect_windows(episodes, grippers, neg_per_cloud=neg_per_cloud, rng=r_collect)
    timing["windows_s"] = time.perf_counter() - t_start
    for name, ws in sets.items():
        say(f"{name}: {ws.info['windows_tested']} windows tested, {ws.info['positives_all']} positive; "
            f"{len(ws)} kept from {ws.info['clouds']} clouds")

    def split_mask(ws: WindowSet, which: str) -> np.ndarray:
        so = ws.info["split_of_group"]
        return np.array([so[int(gr)] == which for gr in ws.groups], dtype=bool)

    train_sets, val_masks = {}, {}
    for name, ws in sets.items():
        trv = ws.take(~split_mask(ws, "test"))
        trv = balance(trv, max_windows, rng=r_balance)
        train_sets[name] = trv
        val_masks[name] = split_mask(trv, "validation")

    # 2) feature selection on the training scenes only (validation and test scenes stay unseen)
    t0 = time.perf_counter()
    pool = generate_pool(pool_size, rng=r_pool)
    sel_lat = [train_sets[n].lattices[~val_masks[n]].astype(np.float64) for n in grippers]
    sel_lab = [train_sets[n].labels[~val_masks[n]] for n in grippers]
    features, fscores = select_features(pool, sel_lat, sel_lab, n_select, rng=r_select)
    timing["selection_s"] = time.perf_counter() - t0
    say(f"selected {len(features)} of {len(pool)} candidate features by F-score")
    command = f"graspkit train haf --seed {seed} --scenes {n_scenes} --labels {labels}" + (
        " --seeding sequential" if seeding == "sequential" else "")
    feat_meta = {"pool_size": len(pool), "n_selected": len(features), "seed": seed,
                 "fscore_min": float(fscores.min()), "fscore_max": float(fscores.max()),
                 "n_regions": {str(k): int((features.n_regions == k).sum()) for k in (2, 3, 4)},
                 "n_symmetry": int((features.kinds == 1).sum()), "labels": labels, "command": command}
    features = FeatureSet(features.rects, features.weights, features.kinds, {**features.meta, **feat_meta})

    # 3) one SVM per gripper, configuration chosen on the validation scenes, scored on the test scenes
    report: dict[str, Any] = {"features": feat_meta, "models": {}}
    models: dict[str, HAFModel] = {}
    for name in grippers:
        t0 = time.perf_counter()
        ws, trv, vm = sets[name], train_sets[name], val_masks[name]
        X = features.evaluate(trv.lattices.astype(np.float64))
        clf = HAFClassifier(**{"random_state": seed, **(classifier or {})})
        clf.fit(X, trv.labels, validation_mask=vm)
        test = ws.take(split_mask(ws, "test"))
        dec = clf.decision_function(features.evaluate(test.lattices.astype(np.float64)))
        test_scores = binary_scores(test.labels, dec > 0)
        info = {k: v for k, v in ws.info.items() if k != "split_of_group"}
        meta = {
            "name": f"haf_svm_{name}",
            "gripper": name,
            "opening_m": get_gripper(name).max_opening,
            "seed": seed,
            "labels": labels,
            "data": {"source": ("rendered tote scenes (graspkit.training.data.sample_scenes), target "
                                "segment with leakage; labels: graspkit.training.data.label_grasps "
                                "(outcome model, no robot imprecision)") if labels == "outcome" else
                               ("synthetic table scenes (graspkit.haf.synthetic); labels: geometric "
                                "finger-clearance test (graspkit.training.haf_windows.geometric_labels)"), **info},
            "counts": {"windows_kept": len(ws), "positive_kept": int(ws.labels.sum()),
                       "train_windows": int((~vm).sum()), "train_positive": int(trv.labels[~vm].sum()),
                       "validation_windows": int(vm.sum()), "validation_positive": int(trv.labels[vm].sum()),
                       "test_windows": int(len(test)), "test_positive": int(test.labels.sum()),
                       "support_vectors": int(clf.svm_.support_vectors_.shape[0])},
            "config": clf.config_,
            "validation": clf.validation_score_,
            "test": test_scores,
            "model_selection": clf.validation_,
            "features": {"file": "haf_features.npz", "n": len(features), "pool_size": len(pool)},
            "command": command,
        }
        model = clf.export(**meta)
        if tests:
            det = detection_scores(tests, name, model, features)
            model.meta["test_detection"] = det
            meta["test_detection"] = det
        timing[f"fit_{name}_s"] = time.perf_counter() - t0
        models[name] = model
        report["models"][name] = meta
        say(f"{name}: {clf.config_}, validation {_fmt(clf.validation_score_)}, test {_fmt(test_scores)}"
            + (f", best grasp succeeds on {meta['test_detection']['top1_success']:.0%} of "
               f"{meta['test_detection']['clouds']} test clouds" if tests else ""))
    # 4) files, all at the end so that a feature set never sits beside models of another one
    features.save(out / "haf_features.npz")
    for name, model in models.items():
        model.meta["timing"] = dict(timing)
        model.save(out / f"haf_svm_{name}.npz")
    timing["total_s"] = time.perf_counter() - t_start
    report["timing"] = timing
    return report


def top1_precision(clouds: np.ndarray, labels: np.ndarray, scores: np.ndarray) -> dict[str, float]:
    """Share of input clouds whose highest-scoring window (if positive) is a good grasp.

    This is what detection relies on: it acts on the best windows, not on all of them.
    """
    clouds = np.asarray(clouds)
    order = np.lexsort((-np.asarray(scores), clouds))
    first = order[np.r_[True, clouds[order][1:] != clouds[order][:-1]]]
    predicted = scores[first] > 0
    good = labels[first] & predicted
    has_pos = np.array([labels[clouds == c].any() for c in clouds[first]])  # per cloud (few hundred)
    return {"precision": float(good.sum() / max(predicted.sum(), 1)), "clouds": int(len(first)),
            "clouds_predicted": int(predicted.sum()), "clouds_with_a_good_window": int(has_pos.sum())}


def _fmt(s: dict[str, float]) -> str:
    return f"acc {s['accuracy']:.3f} prec {s['precision']:.3f} rec {s['recall']:.3f}"
