"""Train and evaluate the learned planner selector from simulated trial outcomes.

For each item and attempt a fresh scene is rendered and the item's segment extracted, exactly
as in :func:`graspkit.evaluate.isolated_trials`.  Every candidate strategy plans on that same
segment; its best grasp is executed with robot imprecision and judged by the outcome model.  The
result is a feature matrix (one row per segment) and a success matrix (one column per strategy).

The selector is evaluated on items it never saw (grouped K-fold over items): the success of its
first choice against the hand-made Table 4.7 and against always-CNA with the vacuum.

References
----------
Thesis section 6.2 (future work), Table 4.7; issue "Strategy, learned planner selection".
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import GraspkitError, InvalidParameterError
from ..strategy.features import FEATURE_NAMES, segment_features
from ..strategy.selector import SELECTOR_STRATEGIES, LearnedSelector, SelectorModel, strategy_key
from ..strategy.table import Strategy, StrategyTable

__all__ = ["SelectorData", "selector_row", "collect_selector_data", "evaluate_selector", "train_selector"]


@dataclass
class SelectorData:
    """Segments' features ``X`` (n, F), successes ``Y`` (n, S) and the item of each row."""

    X: np.ndarray
    Y: np.ndarray
    items: np.ndarray
    strategies: list[Strategy]
    plan_s: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def save(self, path: str | Path) -> None:
        import io

        from ..cloud.io import atomic_write_bytes

        buf = io.BytesIO()
        np.savez_compressed(buf, X=self.X, Y=self.Y, items=self.items.astype("U64"), plan_s=self.plan_s,
                            strategies=np.array([strategy_key(s) for s in self.strategies], dtype="U64"))
        atomic_write_bytes(path, buf.getvalue())


    @classmethod
    def load(cls, path: str | Path, strategies: Sequence[Strategy] = SELECTOR_STRATEGIES) -> "SelectorData":
        """Read data saved by :meth:`save` (no pickle)."""
        with np.load(path, allow_pickle=False) as z:
            keys = [str(k) for k in z["strategies"]]
            if keys != [strategy_key(s) for s in strategies]:
                raise InvalidParameterError(f"{path} holds strategies {keys}, expected other ones")
            return cls(z["X"], z["Y"].astype(bool), z["items"], list(strategies), z["plan_s"])


#: Regularisation strengths tried by the inner cross-validation.
C_GRID = (0.01, 0.03, 0.1, 0.3, 1.0)


def _fold_of(items: np.ndarray, folds: int, seed: int) -> np.ndarray:
    uniq = np.unique(items)
    perm = np.random.default_rng(seed).permutation(uniq)
    where = {it: i % folds for i, it in enumerate(perm)}
    return np.array([where[it] for it in items])


def _first_choice_rate(X: np.ndarray, Y: np.ndarray, items: np.ndarray, C: float, folds: int, seed: int) -> float:
    """Grouped-CV success of the first choice (used to pick C inside a training fold)."""
    fold = _fold_of(items, folds, seed)
    hits = []
    for f in range(folds):
        tr, te = fold != f, fold == f
        if not te.any() or tr.sum() < 2:
            continue
        choice = np.argmax(SelectorModel(C=C).fit(X[tr], Y[tr]).predict_proba(X[te]), axis=1)
        hits.append(Y[te][np.arange(te.sum()), choice])
    return float(np.concatenate(hits).mean()) if hits else 0.0


def choose_C(X: np.ndarray, Y: np.ndarray, items: np.ndarray, *, folds: int = 4, seed: int = 0) -> float:
    """The :data:`C_GRID` value with the best grouped-CV first-choice success (ties: smaller C)."""
    rates = [_first_choice_rate(X, Y, items, C, folds, seed) for C in C_GRID]
    return float(C_GRID[int(np.argmax(rates))])


def _rngs(seed: int, item: str, attempt: int) -> list[np.random.Generator]:
    ss = np.random.SeedSequence([seed, zlib.crc32(item.encode()), attempt, 7])
    return [np.random.default_rng(s) for s in ss.spawn(4 + len(SELECTOR_STRATEGIES) * 2)]


def selector_row(shared: dict[str, Any], task: tuple[str, int]) -> dict[str, Any] | None:
    """One task of :func:`collect_selector_data`: a scene of ``item`` (attempt ``attempt``), every strategy on it.

    ``shared`` holds ``seed``, ``strategies`` and ``imprecision``.  Returns ``x`` (F,) features,
    ``ok`` (S,) success of each strategy's best grasp and ``dt`` (S,) planning times (s), or None
    when the segment is missing or has fewer than 10 points.  Draws only from
    ``(seed, item, attempt)``, so any executor gives the same rows.
    """
    from ..evaluate import evaluate_poses, make_world, perturb_poses
    from ..planners import plan_grasps
    from ..scene import make_scene, render, segment

    item, attempt = task
    strategies = shared["strategies"]
    r = _rngs(shared["seed"], item, attempt)
    scene = make_scene([item], rng=r[0])
    frame = render(scene, rng=r[1])
    try:
        cloud = segment(frame, scene.items[0].label, rng=r[2])
    except GraspkitError:
        return None
    if len(cloud) < 10:
        return None
    feats = segment_features(cloud, rng=r[3])
    world = make_world(scene=scene, item_index=0)
    ok, dt = [], []
    for k, s in enumerate(strategies):
        t1 = time.perf_counter()
        try:
            grasps = plan_grasps(cloud, method=s.planner, gripper=s.gripper, rng=r[4 + 2 * k], **dict(s.params))
        except GraspkitError:
            grasps = None
        dt.append(time.perf_counter() - t1)
        if grasps is None or not len(grasps):
            ok.append(False)
            continue
        executed = perturb_poses(grasps.poses[0], shared["imprecision"], r[5 + 2 * k])
        ok.append(bool(evaluate_poses(world, executed[None], s.gripper).success[0]))
    return {"x": [float(v) for v in np.asarray(feats, dtype=np.float64)], "ok": ok, "dt": dt}


def collect_selector_data(
    items: Sequence[str],
    attempts: int = 6,
    *,
    seed: int = 0,
    strategies: Sequence[Strategy] = SELECTOR_STRATEGIES,
    workers: int = 1,
    scheduler: Any = None,
    journal: str | Path | None = None,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
) -> SelectorData:
    """Render segments of each item and record which strategies' best grasps succeed.

    One task per item and attempt (:func:`selector_row`), each seeded by ``(seed, item, attempt)``:
    the data are the same for every executor.

    Parameters
    ----------
    items : list of str
        ARC'17 item names (see :func:`graspkit.scene.load_catalog`).
    attempts : int
        Scenes per item (>= 1).
    seed : int
        Seeds scenes, rendering, planners and robot imprecision.
    strategies : list of Strategy
        Candidate strategies (the selector's outputs).
    workers, scheduler :
        Where the tasks run (:func:`graspkit.parallel.run_tasks`).
    journal, resume :
        A JSONL journal of the finished tasks (key ``item/attempt``), and whether to resume it.
    progress : callable, optional
        ``progress(message)`` as each item's last task finishes.
    """
    from ..evaluate import ImprecisionParams
    from ..parallel import run_tasks

    if attempts < 1:
        raise InvalidParameterError(f"attempts must be >= 1, got {attempts}")
    tasks = [(item, attempt) for item in items for attempt in range(attempts)]
    shared = {"seed": seed, "strategies": list(strategies), "imprecision": ImprecisionParams()}
    t0 = time.perf_counter()
    count = [0]

    def tick(i: int, res: Any) -> None:
        count[0] += 1
        if progress is not None and (count[0] % attempts == 0 or count[0] == len(tasks)):
            progress(f"{count[0]}/{len(tasks)} item scenes, {time.perf_counter() - t0:.0f} s")

    fp = f"train selector seed={seed} strategies=" + ",".join(strategy_key(s) for s in strategies)
    rows = run_tasks(selector_row, tasks, shared=shared, keys=[f"{it}/{a}" for it, a in tasks], workers=workers,
                     scheduler=scheduler, journal=journal, resume=resume, fingerprint=fp, on_done=tick)
    kept = [(t[0], r) for t, r in zip(tasks, rows) if r is not None]
    return SelectorData(np.array([r["x"] for _, r in kept], dtype=np.float64).reshape(-1, len(FEATURE_NAMES)),
                        np.array([r["ok"] for _, r in kept], dtype=bool).reshape(-1, len(strategies)),
                        np.array([it for it, _ in kept]), list(strategies),
                        np.array([r["dt"] for _, r in kept], dtype=np.float64).reshape(-1, len(strategies)))


def _table_choice(table: StrategyTable, item: str, strategies: Sequence[Strategy]) -> int | None:
    """Column of ``strategies`` that Table 4.7 tries first for ``item`` (None: no strategy)."""
    try:
        first = table.strategies(item)
    except GraspkitError:
        return None
    if not first:
        return None
    want = first[0]
    for k, s in enumerate(strategies):
        if s.label == want.label and (s.planner != "cna" or s.params.get("shape") == want.params.get("shape", "plane")):
            return k
    for k, s in enumerate(strategies):  # same planner and gripper, other parameters
        if s.label == want.label:
            return k
    return None


def evaluate_selector(data: SelectorData, *, folds: int = 5, seed: int = 0, C: float | None = None,
                      table: StrategyTable | None = None) -> dict[str, Any]:
    """Grouped K-fold over items: success of the first choice, held-out items only.

    With ``C=None`` the regularisation is chosen inside each training fold by an inner grouped
    cross-validation (nested: the held-out items never influence it).

    Returns a dict with per-policy success rates over the held-out segments of graspable items
    (items Table 4.7 gives a strategy), plus the oracle (best strategy in hindsight).
    """
    table = table or StrategyTable.default()
    items = np.unique(data.items)
    fold = _fold_of(data.items, folds, seed)
    pred_choice = np.full(len(data.X), -1)
    chosen_C = []
    for f in range(folds):
        train, test = fold != f, fold == f
        if not test.any() or train.sum() < 2:
            continue
        c = C if C is not None else choose_C(data.X[train], data.Y[train], data.items[train], seed=seed)
        chosen_C.append(c)
        model = SelectorModel(C=c).fit(data.X[train], data.Y[train])
        pred_choice[test] = np.argmax(model.predict_proba(data.X[test]), axis=1)
    table_choice = np.array([(-1 if (c := _table_choice(table, it, data.strategies)) is None else c)
                             for it in data.items])
    graspable = table_choice >= 0
    idx = np.arange(len(data.X))
    cna_vac = next(k for k, s in enumerate(data.strategies) if s.planner == "cna" and s.gripper == "vacuum")

    def rate(choice: np.ndarray, mask: np.ndarray) -> float:
        valid = mask & (choice >= 0)
        hits = np.zeros(len(choice), bool)
        hits[valid] = data.Y[idx[valid], choice[valid]]
        return float(hits[mask].mean()) if mask.any() else float("nan")

    out = {
        "folds": folds,
        "C_per_fold": chosen_C,
        "segments": int(len(data.X)),
        "graspable_segments": int(graspable.sum()),
        "items": int(len(items)),
        "selector_first_choice": rate(pred_choice, graspable),
        "table_4_7_first_choice": rate(table_choice, graspable),
        "always_cna_vacuum": rate(np.full(len(idx), cna_vac), graspable),
        "oracle_any_strategy": float(data.Y[graspable].any(axis=1).mean()) if graspable.any() else float("nan"),
        "per_strategy_success": {strategy_key(s): float(data.Y[graspable, k].mean())
                                 for k, s in enumerate(data.strategies)},
    }
    return out


def train_selector(out: str | Path, *, seed: int = 0, attempts: int = 6, items: Sequence[str] | None = None,
                   C: float | None = None, folds: int = 5, data_path: str | Path | None = None,
                   from_data: str | Path | None = None, workers: int = 1, scheduler: Any = None,
                   journal: str | Path | None = None, resume: bool = False,
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Collect data, evaluate held-out, fit on everything, write ``out`` (.npz) and its sidecar.

    ``C=None`` chooses the regularisation by grouped cross-validation over :data:`C_GRID`.
    ``from_data`` reuses data saved earlier with ``data_path`` instead of re-running the trials.
    ``workers``, ``scheduler``, ``journal`` and ``resume`` go to :func:`collect_selector_data`;
    the model is the same for every executor.
    """
    from ..scene import load_catalog

    t0 = time.perf_counter()
    if from_data is not None:
        data = SelectorData.load(from_data)
        names = sorted(set(data.items.tolist()))
    else:
        names = list(items) if items is not None else sorted(load_catalog())
        data = collect_selector_data(names, attempts, seed=seed, workers=workers, scheduler=scheduler,
                                     journal=journal, resume=resume, progress=progress)
    if len(data.X) < 2:
        raise InvalidParameterError("too few segments to train the selector")
    t_collect = time.perf_counter() - t0
    if data_path is not None:
        data.save(data_path)
    held_out = evaluate_selector(data, folds=folds, seed=seed, C=C)
    C_final = C if C is not None else choose_C(data.X, data.Y, data.items, seed=seed)
    model = SelectorModel(C=C_final).fit(data.X, data.Y)
    selector = LearnedSelector(model, data.strategies)
    sidecar = {
        "model": "per-strategy logistic regression on standardised segment features",
        "trained_on": f"{len(names)} ARC'17 items x {attempts} rendered scenes (graspkit.scene), labels from "
                      "graspkit.evaluate's outcome model with 1 cm / 1 deg robot imprecision",
        "command": f"graspkit train selector --seed {seed} --attempts {attempts}",
        "seed": seed,
        "C": C_final,
        "C_selection": "grouped cross-validation over items" if C is None else "given",
        "segments": int(len(data.X)),
        "success_rate_per_strategy": {strategy_key(s): float(data.Y[:, k].mean())
                                      for k, s in enumerate(data.strategies)},
        "held_out_items_evaluation": held_out,
        "collect_s": round(t_collect, 1),
        "median_plan_s": {strategy_key(s): float(np.median(data.plan_s[:, k])) for k, s in enumerate(data.strategies)},
    }
    selector.save(out, sidecar)
    return sidecar
