"""Labelled HAF windows: the first step of training the shipped HAF models.

A cloud becomes rolled height grids; every window HAF would test at run time
(:func:`graspkit.haf.detect.evaluated_windows`) becomes a grasp pose exactly as detection would
emit it (:func:`graspkit.haf.detect.cell_poses`), and a *labeller* says whether that grasp
succeeds.  ``"outcome"`` labels come from the evaluation package's outcome model on rendered
scenes (:func:`scene_episodes`); ``"geometric"`` labels from a finger-clearance test on the height
grid itself (:func:`geometric_labels`) on synthetic table scenes (:func:`synthetic_episodes`).
:func:`collect_windows` turns the clouds into labelled windows; a window set stores each window's
integral-image lattice, so any feature set can be evaluated on it later.  The later steps are in
:mod:`graspkit.training.haf`.

References
----------
Thesis section 3.1.1 (HAF trained with an SVM, F-score feature selection).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
from scipy import ndimage

from ..errors import GraspkitError
from ..grippers import GripperSpec, get_gripper
from ..haf.detect import cell_poses, evaluated_windows, grasp_heights, hand_cells
from ..haf.features import window_lattices
from ..haf.grid import HeightGrids, height_grids
from ..haf.params import HAFDetectParams, HAFGridParams

__all__ = ["WindowSet", "Episode", "geometric_labels", "windows_from_cloud", "synthetic_episodes", "synthetic_episode",
           "scene_episodes", "scene_episode", "episode_pools", "outcome_labeller", "geometric_labeller",
           "cloud_windows", "collect_windows", "balance"]


#: A labeller: ``(grids, roll, row, col, poses) -> (M,) bool``.
Labeller = Callable[[HeightGrids, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass
class WindowSet:
    """Labelled windows of one gripper.

    Attributes
    ----------
    lattices : (M, 225) float64
        Integral-image lattice of each window (:func:`graspkit.haf.features.window_lattices`).
    labels : (M,) bool
        Grasp succeeds.
    groups : (M,) int
        Scene index (for grouped train / validation / test splits).
    clouds : (M,) int
        Index of the HAF input cloud the window came from (one scene can give several segments).
    info : dict
        Where the windows came from.
    """

    lattices: np.ndarray
    labels: np.ndarray
    groups: np.ndarray
    clouds: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.clouds is None:
            self.clouds = np.asarray(self.groups).copy()

    def __len__(self) -> int:
        return len(self.labels)

    def take(self, index: np.ndarray) -> "WindowSet":
        """Subset by index or mask."""
        return WindowSet(self.lattices[index], self.labels[index], self.groups[index], self.clouds[index],
                         dict(self.info))

    @classmethod
    def concatenate(cls, sets: Sequence["WindowSet"], info: dict[str, Any] | None = None) -> "WindowSet":
        """Join window sets."""
        sets = [s for s in sets if len(s)]
        if not sets:
            return cls(np.zeros((0, 225)), np.zeros(0, bool), np.zeros(0, int), np.zeros(0, int), dict(info or {}))
        return cls(np.concatenate([s.lattices for s in sets]), np.concatenate([s.labels for s in sets]),
                   np.concatenate([s.groups for s in sets]), np.concatenate([s.clouds for s in sets]),
                   dict(info or sets[0].info))


def geometric_labels(grids: HeightGrids, roll: np.ndarray, row: np.ndarray, col: np.ndarray,
                     gripper: GripperSpec, params: HAFDetectParams | None = None,
                     *, tol: float = 0.003, min_grip: float = 0.01) -> np.ndarray:
    """Finger-clearance labels on the height grid (a stand-in for the outcome model).

    A top-down grasp centred on a cell is good when both finger footprints (:func:`hand_cells`)
    are no higher than the fingertip height (they can descend), and the object stands at least
    ``min_grip`` above the fingertips all along the centre line between them, over the whole
    finger depth (there is material to squeeze across the full jaw, which rules out corners and
    ends that would slip).  The fingertip height is the one detection uses
    (:func:`graspkit.haf.detect.grasp_heights`).

    Returns
    -------
    (M,) bool
    """
    p = params or HAFDetectParams()
    a, t, b = hand_cells(gripper, grids.cell_size)
    g = grasp_heights(grids, gripper, p)[roll, row, col]
    di = np.arange(-(a + t), a + t + 1)
    dj = np.arange(-b, b + 1)
    patch = grids.heights[roll[:, None, None], row[:, None, None] + di[None, :, None],
                          col[:, None, None] + dj[None, None, :]]  # (M, 2(a+t)+1, 2b+1)
    finger = np.abs(di) > a
    finger_top = patch[:, finger].max(axis=(1, 2))
    centre_low = patch[:, a + t].min(axis=1)
    return (finger_top <= g + tol) & (centre_low >= g + min_grip)


#: ``labeller(grids, roll, row, col, poses, gripper) -> (M,) bool`` for one HAF input cloud.
EpisodeLabeller = Callable[[HeightGrids, np.ndarray, np.ndarray, np.ndarray, np.ndarray, GripperSpec], np.ndarray]

SPLITS = ("train", "train", "train", "validation", "test")


@dataclass
class Episode:
    """One HAF input cloud with the means to label any grasp on it.

    Attributes
    ----------
    points : (N, 3) float
        The cloud HAF sees (a segment in the world frame, or a synthetic table scene).
    labeller : callable
        ``labeller(grids, roll, row, col, poses, gripper) -> (M,) bool``.
    group : int
        Scene index.
    split : {"train", "validation", "test"}
        Whole scenes are assigned to one split (every fifth is validation, every fifth test).
    info : dict
        E.g. the item names.
    """

    points: np.ndarray
    labeller: EpisodeLabeller
    group: int
    split: str
    info: dict[str, Any] = field(default_factory=dict)


def windows_from_cloud(points: np.ndarray, labeller: Labeller, *, up: Any = (0.0, 0.0, 1.0),
                       grid_params: HAFGridParams | None = None, det_params: HAFDetectParams | None = None,
                       gripper: GripperSpec, group: int = 0, cloud: int | None = None) -> WindowSet:
    """All windows HAF tests on ``points``, labelled by ``labeller`` on the grasps detection would emit."""
    gp = grid_params or HAFGridParams()
    dp = det_params or HAFDetectParams()
    grids = height_grids(points, gp, up=up)
    tested = evaluated_windows(grids, gp.search_area, dp)
    r, i, j = np.nonzero(tested)
    if not len(r):
        return WindowSet(np.zeros((0, 225)), np.zeros(0, bool), np.zeros(0, int), np.zeros(0, int))
    poses = cell_poses(grids, r, i, j, grasp_heights(grids, gripper, dp)[r, i, j])
    labels = np.asarray(labeller(grids, r, i, j, poses), dtype=bool)
    return WindowSet(window_lattices(grids.integral, r, i, j), labels, np.full(len(r), group),
                     np.full(len(r), group if cloud is None else cloud))


def balance(ws: WindowSet, max_windows: int, pos_fraction: float = 0.5,
            rng: None | int | np.random.Generator = None) -> WindowSet:
    """At most ``max_windows`` windows, positives up to ``pos_fraction`` of them (random subset)."""
    from .._validate import as_rng

    g = as_rng(rng)
    pos, neg = np.flatnonzero(ws.labels), np.flatnonzero(~ws.labels)
    n_pos = min(len(pos), int(pos_fraction * max_windows))
    n_neg = min(len(neg), max_windows - n_pos)
    idx = np.concatenate([g.choice(pos, n_pos, replace=False), g.choice(neg, n_neg, replace=False)])
    return ws.take(np.sort(idx))


def geometric_labeller(det_params: HAFDetectParams) -> EpisodeLabeller:
    """The :func:`geometric_labels` labeller of an episode."""
    def lab(grids: HeightGrids, r: np.ndarray, i: np.ndarray, j: np.ndarray, poses: np.ndarray,
            gripper: GripperSpec) -> np.ndarray:
        return geometric_labels(grids, r, i, j, gripper, det_params)
    return lab


def synthetic_episodes(n_scenes: int, rng: None | int | np.random.Generator = None,
                       det_params: HAFDetectParams | None = None) -> Iterator[Episode]:
    """Random synthetic table scenes with geometric labels (no simulator needed)."""
    from .._validate import as_rng

    g = as_rng(rng)
    lab = geometric_labeller(det_params or HAFDetectParams())
    for s in range(int(n_scenes)):
        yield synthetic_episode(s, g, lab)


def synthetic_episode(s: int, g: np.random.Generator, lab: EpisodeLabeller) -> Episode:
    """Scene ``s`` of :func:`synthetic_episodes`, drawn from ``g``."""
    from ..haf.synthetic import height_field_cloud, random_scene

    objs = random_scene(g)
    pts = height_field_cloud(objs, noise=0.001, table=bool(g.random() < 0.5), dropout=0.2, rng=g)
    return Episode(pts, lab, s, SPLITS[s % len(SPLITS)], {"objects": [o.kind for o in objs]})


def scene_episodes(n_scenes: int, rng: None | int | np.random.Generator = None, *,
                   items: Sequence[str] | str | None = None, focus: Sequence[str] | None = None,
                   focus_share: float = 0.6, clutter: tuple[int, int] = (1, 2),
                   robust_trials: int = 6, robust_min_rate: float = 0.34) -> Iterator[Episode]:
    """Rendered tote scenes, one target segment each, labelled by the outcome model.

    Scenes come from :func:`graspkit.training.data.sample_scenes` (rendered with sensor noise,
    the target's segment with leakage, as the vision pipeline hands it over).  Labels are
    :func:`graspkit.training.data.label_grasps` of the target (no robot imprecision).  Every scene
    and its labels draw from the one generator ``rng`` in turn (the scenes are not independent
    tasks; :func:`scene_episode` with one generator per scene is).

    Parameters
    ----------
    items : list of str, optional
        Items to draw from.  Default: every catalog item that is not deformable.  HAF sees only
        geometry; the outcome model lets the fingers pinch a fold of a deformable item almost
        anywhere, so its windows would teach "any bump is a grasp" and contradict the rigid
        items' windows of the same shape.
    focus : list of str, optional
        Items drawn for a share ``focus_share`` of the scenes, so that the narrow gripper sees
        enough graspable geometry.  Default: the rigid Pincher-compatible items (thesis Table 4.1)
        and the rigid items whose two smaller official dimensions both fit the Pincher's 3.5 cm
        (bars such as the flashlight).
    clutter : (int, int)
        Items per scene (inclusive range); the target is one of them.
    robust_trials, robust_min_rate : int, float
        A grasp that succeeds at its nominal pose is executed again ``robust_trials`` times under
        the default robot imprecision (1 cm, 1 deg; :class:`graspkit.evaluate.trials.ImprecisionParams`)
        and stays positive only if at least ``robust_min_rate`` of those succeed.  Nominally good
        grasps at the edge of a feasible region would fail on the robot anyway; without this the
        SVM learns them as much as the robust centres.  ``robust_trials=0`` keeps nominal labels.
    """
    from .._validate import as_rng

    g = as_rng(rng)
    pools = episode_pools(items, focus)
    for s in range(int(n_scenes)):
        ep = scene_episode(s, g, g, pools, focus_share=focus_share, clutter=clutter, robust_trials=robust_trials,
                           robust_min_rate=robust_min_rate)
        if ep is not None:
            yield ep[0]


def episode_pools(items: Sequence[str] | str | None = None,
                  focus: Sequence[str] | None = None) -> tuple[list[str], list[str]]:
    """The item pool and the focus pool of :func:`scene_episodes` (see there)."""
    from ..scene.catalog import load_catalog

    cat = load_catalog()
    pool_items = list(items) if items is not None else sorted(n for n, s in cat.items() if not s.deformable)
    focus_items = list(focus) if focus is not None else sorted(
        n for n in pool_items if not cat[n].deformable
        and (cat[n].pincher or sorted(cat[n].dimensions_m)[1] <= 0.035))
    return pool_items, focus_items


def outcome_labeller(scene: Any, k: int, rng: np.random.Generator, *, robust_trials: int = 6,
                     robust_min_rate: float = 0.34) -> EpisodeLabeller:
    """The outcome-model labeller of item ``k`` of ``scene`` (robot imprecision drawn from ``rng``)."""
    from .data import label_grasps, scene_world
    from ..evaluate.imprecision import ImprecisionParams, perturb_poses

    cache: dict[str, Any] = {}

    def lab(grids: HeightGrids, r: np.ndarray, i: np.ndarray, j: np.ndarray, poses: np.ndarray,
            gripper: GripperSpec) -> np.ndarray:
        if "world" not in cache:
            cache["world"] = scene_world(scene, k)
        ok = np.asarray(label_grasps(scene, k, poses, gripper, world=cache["world"])[0], dtype=bool)
        if robust_trials > 0 and ok.any():
            pos = np.flatnonzero(ok)
            executed = perturb_poses(np.repeat(poses[pos], robust_trials, axis=0), ImprecisionParams(), rng=rng)
            again = label_grasps(scene, k, executed, gripper, world=cache["world"])[0]
            rate = np.asarray(again, dtype=float).reshape(len(pos), robust_trials).mean(axis=1)
            ok[pos[rate < robust_min_rate]] = False
        return ok
    return lab


def scene_episode(s: int, g: np.random.Generator, label_rng: np.random.Generator,
                  pools: tuple[list[str], list[str]], *, focus_share: float = 0.6, clutter: tuple[int, int] = (1, 2),
                  robust_trials: int = 6, robust_min_rate: float = 0.34) -> tuple[Episode, Any, int] | None:
    """Scene ``s`` of :func:`scene_episodes`: drawn from ``g``, its labels' imprecision from ``label_rng``.

    ``pools`` is :func:`episode_pools`.  Returns ``(episode, scene, target index)``, or None when
    no target with enough points was rendered.
    """
    from .data import sample_scenes

    pool_items, focus_items = pools
    pool = focus_items if (focus_items and g.random() < focus_share) else pool_items
    ts = next(iter(sample_scenes(pool, 1, rng=g, clutter=clutter)), None)
    if ts is None:
        return None
    scene, _, seg, k = ts
    lab = outcome_labeller(scene, k, label_rng, robust_trials=robust_trials, robust_min_rate=robust_min_rate)
    pts = np.asarray(seg.points if hasattr(seg, "points") else seg)
    pts = pts[np.isfinite(pts).all(axis=1)]
    return Episode(pts, lab, s, SPLITS[s % len(SPLITS)],
                   {"target": scene.items[k].name, "items": [it.name for it in scene.items]}), scene, k


def cloud_windows(ep: Episode, specs: Sequence[GripperSpec], g: np.random.Generator, *, cloud: int,
                  neg_per_cloud: int = 500, grid_params: HAFGridParams | None = None,
                  det_params: HAFDetectParams | None = None) -> dict[str, tuple[WindowSet, int, int]]:
    """The kept windows of one cloud for every gripper, with its windows tested and positive.

    One step of :func:`collect_windows` (see there); the negatives kept are drawn from ``g``.
    Sets ``ep.info["positive_windows"]``.  Empty when the cloud gives no height grid or window.

    Returns
    -------
    dict
        ``{gripper name: (WindowSet, windows tested, positive windows)}``.
    """
    gp = grid_params or HAFGridParams()
    dp = det_params or HAFDetectParams()
    try:
        grids = height_grids(ep.points, gp)
    except GraspkitError:
        return {}
    tested = evaluated_windows(grids, gp.search_area, dp)
    r, i, j = np.nonzero(tested)
    if not len(r):
        return {}
    labels = {}
    for spec in specs:
        poses = cell_poses(grids, r, i, j, grasp_heights(grids, spec, dp)[r, i, j])
        labels[spec.name] = np.asarray(ep.labeller(grids, r, i, j, poses, spec), dtype=bool)
    ep.info["positive_windows"] = {name: int(v.sum()) for name, v in labels.items()}
    any_pos = np.logical_or.reduce(list(labels.values()))
    # hard negatives: tested windows within the smoothing footprint (and +-1 roll) of a positive
    pos_grid = np.zeros(grids.shape, dtype=bool)
    pos_grid[r[any_pos], i[any_pos], j[any_pos]] = True
    near = ndimage.binary_dilation(pos_grid, structure=np.ones((3, 5, 9), dtype=bool))[r, i, j] & ~any_pos
    hard = np.flatnonzero(near)
    hard = g.choice(hard, min(len(hard), neg_per_cloud), replace=False)
    neg = np.setdiff1d(np.flatnonzero(~any_pos), hard)
    keep = np.sort(np.concatenate([np.flatnonzero(any_pos), hard,
                                   g.choice(neg, min(len(neg), neg_per_cloud), replace=False)]))
    lat = window_lattices(grids.integral, r[keep], i[keep], j[keep]).astype(np.float32)
    return {spec.name: (WindowSet(lat, labels[spec.name][keep], np.full(len(keep), ep.group), np.full(len(keep), cloud)),
                        len(r), int(labels[spec.name].sum())) for spec in specs}


def collect_windows(episodes: Iterable[Episode], grippers: Sequence[str | GripperSpec], *,
                    neg_per_cloud: int = 500, rng: None | int | np.random.Generator = None,
                    grid_params: HAFGridParams | None = None, det_params: HAFDetectParams | None = None,
                    keep_test: bool = True) -> tuple[dict[str, WindowSet], list[Episode]]:
    """Labelled windows of every episode for every gripper, and the test episodes.

    Per cloud the height grids, tested windows and lattices are computed once; each gripper's
    grasp poses (its own fingertip heights) are labelled.  All windows positive for some gripper
    are kept, plus up to ``neg_per_cloud`` hard negatives (within the 5 x 9 smoothing footprint
    and one roll of a positive: the near misses detection must rank below the positives) and
    ``neg_per_cloud`` random others (the negatives vastly outnumber the positives).
    Test episodes are returned too, for the detection-level test (:func:`detection_scores`).
    """
    from .._validate import as_rng

    g = as_rng(rng)
    gp = grid_params or HAFGridParams()
    dp = det_params or HAFDetectParams()
    specs = [get_gripper(x) for x in grippers]
    out: dict[str, list[WindowSet]] = {s.name: [] for s in specs}
    totals = {s.name: [0, 0] for s in specs}
    tests: list[Episode] = []
    split_of: dict[int, str] = {}
    for c, ep in enumerate(episodes):  # loop over clouds; windows are vectorised
        split_of[ep.group] = ep.split
        if ep.split == "test" and keep_test:
            tests.append(ep)
        got = cloud_windows(ep, specs, g, cloud=c, neg_per_cloud=neg_per_cloud, grid_params=gp, det_params=dp)
        for name, (ws, tested, positive) in got.items():
            out[name].append(ws)
            totals[name][0] += tested
            totals[name][1] += positive
    sets = {}
    for spec in specs:
        ws = WindowSet.concatenate(out[spec.name])
        ws.info = {"clouds": len(split_of), "windows_tested": totals[spec.name][0],
                   "positives_all": totals[spec.name][1], "negatives_kept_per_cloud": neg_per_cloud,
                   "split_of_group": split_of}
        sets[spec.name] = ws
    return sets, tests
