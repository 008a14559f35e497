"""Training of the shipped AGILE SVMs: rendered scenes, antipodal labels, HOG, LinearSVC, files.

1. **Labelled hands.**  :func:`training_clouds` builds scenes with
   :func:`graspkit.scene.make_scene` (one to three ARC'17 items on a floor) and renders each
   with four SR300 depth cameras 45 degrees above the floor around the target (agile_grasp
   was trained on clouds merged from two sensors); the target item's segments (sensor noise,
   segmentation leakage) are merged.  A single top-down view sees almost none of the side
   surfaces fingers close on, so it holds hardly any antipodal hand.  On each cloud the
   detector's own geometric stage (:func:`graspkit.agile.detect.find_hands`) samples frames
   and hands.  Full antipodal hands are positives, hands
   that are not antipodal at all are negatives, half antipodal ones are left out (as the paper
   labelled its data automatically).  At most ``max_per_scene`` hands per scene are kept,
   balanced between the classes.
2. **Classifier.**  :class:`graspkit.agile.classifier.AgileClassifier` (standardisation +
   ``LinearSVC``) is fitted on the hands of the training scenes; ``C`` is chosen on held-out
   validation scenes (a grouped split, so no scene is in both), then refitted on the training
   scenes and scored on validation.
3. **Files.**  ``agile_svm_<gripper>.npz`` and a ``.json`` sidecar with the data, counts, the
   validation precision / recall and the seed.

References
----------
Thesis section 3.1.2 (training set labelled automatically by the antipodal condition).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ..grippers import get_gripper
from ..parallel import check_workers
from .._validate import as_rng
from ..agile.antipodal import FULL_ANTIPODAL, NOT_ANTIPODAL
from ..agile.classifier import AgileClassifier, binary_scores
from ..agile.descriptors import hand_descriptors
from ..agile.detect import find_hands
from ..agile.params import DescriptorParams, DetectParams

__all__ = ["look_at", "training_clouds", "training_cloud", "scene_hands", "hand_dataset", "train_agile"]

log = logging.getLogger(__name__)


def look_at(position: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """``cam2world`` of a camera at ``position`` looking at ``target`` (optical z forward, image y down)."""
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = x, np.cross(z, x), z, position
    return pose


def training_clouds(items: str | Sequence[str], n: int, *, rng: None | int | np.random.Generator = None,
                    n_views: int = 4, distance: float = 0.6, elevation_deg: float = 45.0,
                    min_points: int = 100) -> Any:
    """Yield ``(cloud, item name)``: a target item seen by ``n_views`` depth cameras around it, merged.

    Scenes hold one to three items on a bare floor (:func:`graspkit.scene.make_scene`), the
    cameras look at the target from ``distance`` at ``elevation_deg`` above the floor, evenly
    spread in azimuth from a random start.  Scenes whose target shows fewer than ``min_points``
    points are skipped.
    """
    from ..evaluate.trials import resolve_items

    g = as_rng(rng)
    names = resolve_items(items)
    for _ in range(int(n)):  # one scene per step
        got = training_cloud(names, g, n_views=n_views, distance=distance, elevation_deg=elevation_deg,
                             min_points=min_points)
        if got is not None:
            yield got


def training_cloud(names: Sequence[str], g: np.random.Generator, *, n_views: int = 4, distance: float = 0.6,
                   elevation_deg: float = 45.0, min_points: int = 100) -> tuple[Any, str] | None:
    """One scene of :func:`training_clouds`, drawn from ``g``: ``(cloud, item name)`` or None (too few points)."""
    from ..cloud.types import Cloud
    from ..scene import make_scene, render, segment
    from ..scene.camera import Camera

    el = np.radians(elevation_deg)
    k = int(g.integers(1, 4))
    chosen = [names[i] for i in g.choice(len(names), size=k, replace=False)]
    scene = make_scene(chosen, rng=g, tote=None, clutter=k > 1)
    idx = int(g.integers(len(scene.items)))
    target = scene.items[idx].pose[:3, 3]
    az = g.uniform(0, 2 * np.pi)
    parts = []
    for a in az + np.arange(n_views) * (2 * np.pi / n_views):
        pos = target + distance * np.array([np.cos(el) * np.cos(a), np.cos(el) * np.sin(a), np.sin(el)])
        frame = render(scene, Camera.from_model("sr300", look_at(pos, target)), rng=g)
        parts.append(segment(frame, scene.items[idx].label, rng=g).points)
    pts = np.concatenate(parts)
    return (Cloud(pts), scene.items[idx].name) if len(pts) >= min_points else None


def hand_dataset(
    n_scenes: int,
    gripper: str,
    *,
    rng: None | int | np.random.Generator = None,
    items: str | Sequence[str] = "all",
    num_samples: int = 300,
    max_per_scene: int = 300,
    descriptor: DescriptorParams | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Descriptors and antipodal labels of hands on rendered scenes.

    Returns
    -------
    dict
        ``x`` (M, F) float32, ``y`` (M,) bool (full antipodal), ``groups`` (M,) scene index,
        ``counts`` (candidates, full, half, none over all scenes) and ``items`` drawn.
    """
    g = as_rng(rng)
    spec = get_gripper(gripper)
    dp_desc = descriptor or DescriptorParams()
    xs, ys, gs = [], [], []
    totals = np.zeros(4, dtype=np.int64)
    drawn: list[str] = []
    for s, (cloud, name) in enumerate(training_clouds(items, n_scenes, rng=g)):  # one scene per step
        x, y, counts = scene_hands(cloud, spec, g, num_samples=num_samples, max_per_scene=max_per_scene,
                                   descriptor=dp_desc)
        totals += counts
        drawn.append(name)
        if len(y):
            xs.append(x)
            ys.append(y)
            gs.append(np.full(len(y), s))
        if progress is not None and (s + 1) % 10 == 0:
            progress(f"{spec.name}: {s + 1}/{n_scenes} scenes, {sum(len(y) for y in ys)} hands")
    if not xs:
        raise InvalidParameterError("no hand was found on any training scene")
    return {"x": np.concatenate(xs), "y": np.concatenate(ys), "groups": np.concatenate(gs),
            "counts": {"candidates": int(totals[0]), "full_antipodal": int(totals[1]),
                       "half_antipodal": int(totals[2]), "not_antipodal": int(totals[3])},
            "items": sorted(set(drawn))}


def scene_hands(cloud: Any, spec: Any, g: np.random.Generator, *, num_samples: int = 300, max_per_scene: int = 300,
                descriptor: DescriptorParams | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hands kept on one cloud: descriptors ``(M, F)`` float32, labels ``(M,)`` bool and the
    counts ``(4,)`` int (candidates, full, half, not antipodal); hands and the kept ones drawn from ``g``."""
    dp = DetectParams(num_samples=num_samples)
    search = find_hands(cloud, spec, up=np.array([0.0, 0.0, 1.0]), rng=g, detect_params=dp)
    lab = search.antipodal
    counts = np.array([len(lab), (lab == FULL_ANTIPODAL).sum(), (lab == 1).sum(), (lab == NOT_ANTIPODAL).sum()],
                      dtype=np.int64)
    pos, neg = np.flatnonzero(lab == FULL_ANTIPODAL), np.flatnonzero(lab == NOT_ANTIPODAL)
    n_pos = min(len(pos), max_per_scene // 2)
    n_neg = min(len(neg), max_per_scene - n_pos)
    keep = np.concatenate([g.choice(pos, n_pos, replace=False), g.choice(neg, n_neg, replace=False)])
    if not len(keep):
        return np.zeros((0, 0), np.float32), np.zeros(0, bool), counts
    hands = search.hands.take(np.sort(keep))
    return (hand_descriptors(hands, descriptor or DescriptorParams()),
            search.antipodal[np.sort(keep)] == FULL_ANTIPODAL, counts)


def _split(groups: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """Validation mask holding out ``fraction`` of the scenes."""
    ug = rng.permutation(np.unique(groups))
    n_va = max(int(round(fraction * len(ug))), 1)
    return np.isin(groups, ug[:n_va])


def train_agile(
    out_dir: str | Path,
    *,
    seed: int = 0,
    n_scenes: int = 150,
    grippers: Sequence[str] = ("pincher", "agile"),
    num_samples: int = 500,
    max_per_scene: int = 150,
    c_values: Sequence[float] = (0.001, 0.01),
    validation_fraction: float = 0.25,
    items: str | Sequence[str] | None = None,
    seeding: str = "tasks",
    workers: int = 1,
    scheduler: Any = None,
    journal: str | Path | None = None,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Regenerate ``agile_svm_<gripper>.npz`` (+ sidecars) in ``out_dir`` from a seed.

    Parameters
    ----------
    out_dir : path
        Output folder (``graspkit/data`` to refresh the shipped files).
    seed : int
        Seeds the scenes, the samples and the split: the same seed gives the same files.
    n_scenes : int
        Rendered scenes per gripper.
    grippers : sequence of str
        Grippers to train a model for.
    num_samples : int
        Samples per scene.
    max_per_scene : int
        Hands kept per scene (balanced).
    c_values : sequence of float
        SVM ``C`` candidates, chosen by validation F1.
    validation_fraction : float
        Share of the scenes held out for validation.
    items : "all", "compatible", list or comma-separated str, optional
        Items the scenes draw from; default: the items thesis Table 4.1 marks graspable by the
        Pincher for the Pincher (most others are wider than its 3.5 cm), all items otherwise.
    seeding : {"tasks", "sequential"}
        ``"tasks"``: every scene draws from its own seed and the scenes of all grippers run as one
        batch of tasks (:func:`graspkit.training.agile_tasks.task_hand_datasets`), with the same
        files on every executor.  ``"sequential"``: each gripper's scenes draw in turn from one
        generator, in this process (the seeding of the files shipped before scenes were tasks;
        their sidecars' ``command`` says so).
    workers, scheduler :
        Where the scenes run (:func:`graspkit.parallel.run_tasks`); the files are the same for every choice.
    journal, resume :
        A JSONL journal of the finished scenes, and whether to resume it (skip the scenes in it).

    Returns
    -------
    dict
        Per gripper: the sidecar written.
    """
    from ..evaluate.trials import resolve_items
    from .agile_tasks import task_hand_datasets

    parallel = check_workers(workers) > 1 or scheduler is not None
    if seeding not in ("tasks", "sequential"):
        raise InvalidParameterError(f"seeding must be 'tasks' or 'sequential', got {seeding!r}")
    if seeding == "sequential" and (parallel or resume):
        raise InvalidParameterError(f"seeding='sequential' runs in this process only, without a journal (workers=1, "
                                    f"no scheduler, resume=False), got workers={workers!r}, scheduler={scheduler!r}, "
                                    f"resume={resume!r}; use seeding='tasks'")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {"models": {}}
    t_all = time.perf_counter()
    specs = [get_gripper(name) for name in grippers]
    uses = []
    for spec in specs:
        use = items if items is not None else ("compatible" if spec.name == "pincher" else "all")
        uses.append(resolve_items("compatible", spec) if use == "compatible" else use)
    command = f"graspkit train agile --seed {seed} --scenes {n_scenes} --grippers {' '.join(grippers)}" + (
        " --seeding sequential" if seeding == "sequential" else "")
    batch: list[dict[str, Any]] = []
    split_rngs: list[np.random.Generator] = []
    t_batch = 0.0
    if seeding == "tasks":  # the scenes of every gripper, one task each, in one batch
        kids = [np.random.SeedSequence([seed, k]).spawn(2) for k in range(len(specs))]
        split_rngs = [np.random.default_rng(kk[1]) for kk in kids]
        fp = f"train agile seed={seed} scenes={n_scenes} samples={num_samples} per_scene={max_per_scene} " + " ".join(
            f"{sp.name}:{u if isinstance(u, str) else ','.join(u)}" for sp, u in zip(specs, uses))
        batch = task_hand_datasets([(sp, resolve_items(u)) for sp, u in zip(specs, uses)], n_scenes,
                                   [kk[0] for kk in kids], num_samples=num_samples, max_per_scene=max_per_scene,
                                   workers=workers, scheduler=scheduler, journal=journal, resume=resume,
                                   fingerprint=fp, progress=progress)
        t_batch = time.perf_counter() - t_all
    for k, spec in enumerate(specs):
        t0 = time.perf_counter()
        if seeding == "tasks":
            data, g = batch[k], split_rngs[k]
        else:
            g = np.random.default_rng([seed, k])
            data = hand_dataset(n_scenes, spec.name, rng=g, items=uses[k], num_samples=num_samples,
                                max_per_scene=max_per_scene, progress=progress)
        t_data = time.perf_counter() - t0 + t_batch
        x, y, groups = data["x"], data["y"], data["groups"]
        va = _split(groups, validation_fraction, g)
        tr = ~va
        selection = []
        best = None
        for c in c_values:
            clf = AgileClassifier(C=float(c), random_state=seed).fit(x[tr], y[tr])
            sc = binary_scores(y[va], clf.predict(x[va]))
            sc["C"] = float(c)
            selection.append(sc)
            if best is None or sc["f1"] > best[1]["f1"]:
                best = (clf, sc)
        assert best is not None
        clf, val = best
        train_sc = binary_scores(y[tr], clf.predict(x[tr]))
        info = {
            "command": command,
            "gripper": spec.name, "opening_m": spec.max_opening, "seed": seed,
            "data": {"source": "rendered scenes (graspkit.training.agile.training_clouds: 1-3 ARC'17 items on a "
                               "floor, four SR300 views 45 deg up around the target, sensor noise, "
                               "segmentation leakage)",
                     "labels": "antipodal (graspkit.agile.antipodal): full = positive, none = negative, "
                               "half left out",
                     "scenes": int(n_scenes), "samples_per_scene": int(num_samples), "items": data["items"]},
            "counts": {**data["counts"], "hands": int(len(y)), "positive": int(y.sum()),
                       "train_hands": int(tr.sum()), "validation_hands": int(va.sum()),
                       "validation_scenes": int(len(np.unique(groups[va])))},
            "classifier": {"kind": "LinearSVC on standardised HOG", "C": val["C"], "class_weight": "balanced",
                           "features": int(x.shape[1])},
            "descriptor": vars(DescriptorParams()),
            "model_selection": selection,
            "train": train_sc,
            "validation": {k2: v for k2, v in val.items() if k2 != "C"},
            "timing": {"data_s": round(t_data, 1), "total_s": round(time.perf_counter() - t0, 1)},
        }
        model = clf.to_model(DescriptorParams(), info)
        model.save(out / f"agile_svm_{spec.name}.npz")
        report["models"][spec.name] = info
        if progress is not None:
            progress(f"{spec.name}: validation precision {val['precision']:.3f} recall {val['recall']:.3f} "
                     f"(C={val['C']}) on {int(va.sum())} hands")
    report["total_s"] = round(time.perf_counter() - t_all, 1)
    return report
