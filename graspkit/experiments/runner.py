"""The chapter 4 reproduction: oracle Table 4.1, isolated-item trials per strategy, AGILE vs HAF,
the combined "try twice" scheme, and the clutter / stow results when those modules exist.

:func:`run_experiments` measures everything and returns an :class:`ExperimentResults`;
:func:`write_experiments` turns it into ``index.md``, one markdown page per table, PNG figures and
``experiments.json``.  The command ``graspkit experiments --out docs/experiments/`` does both.

Every trial draws its scene from ``(seed, item, attempt)`` (see :mod:`graspkit.evaluate.trials`), so
the strategies of one item see the same scenes, and the combined scheme's second try is the second
strategy's attempt on the same, undisturbed scene (a failed grasp moves nothing in simulation).

References
----------
Thesis chapter 4 (sections 4.1.1-4.1.4, Tables 4.1-4.7, Figures 4.2-4.8), section 5.2 and Table 1.2.
"""

from __future__ import annotations

import json
import logging
import time
import zlib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import GraspkitError, InvalidParameterError
from .oracle import oracle_item

__all__ = ["ExperimentParams", "ExperimentResults", "quick_params", "run_experiments", "load_experiments",
           "merge_results", "STAGES",
           "planner_available", "strategy_items", "combine_strategies", "QUICK_ITEMS", "STRATEGIES"]

log = logging.getLogger(__name__)

#: The thesis's three strategies (Tables 4.3, 4.4, 4.5), as (planner, gripper).
STRATEGIES: tuple[tuple[str, str], ...] = (("cna", "vacuum"), ("cna", "pincher"), ("haf", "pincher"))

#: ``--quick`` items: one per strategy, and duct tape has two strategies (HAF first, CNA+vacuum second).
QUICK_ITEMS = ("composition_book", "balloons", "duct_tape")

#: Planners that run with Baxter's reachability filter (the thesis's "grasp not reachable" is a HAF
#: finding; CNA's preassigned wrist rolls make it reachable, section 5.3).
ROBOT_PLANNERS = ("haf", "agile")

#: The measured parts of a run, in order.
STAGES = ("oracle", "strategies", "comparison", "clutter", "future")

_TILT_DEG = 15.0  # an approach more than this off straight down counts as "tilted" (Table 1.2)


@dataclass(frozen=True)
class ExperimentParams:
    """Settings of one reproduction run.

    Parameters
    ----------
    seed : int
        Seeds every scene, render, planner and imprecision draw.
    attempts : int
        Attempts per item and strategy (the thesis: 10).
    items : tuple of str, optional
        Restrict every experiment to these catalog items (default: all 40).
    quick : bool
        CI smoke mode (set by :func:`quick_params`); changes nothing else by itself.
    oracle_placements : int
        Stable placements per item and gripper in the Table 4.1 oracle.
    oracle_candidates : int
        Candidate poses per sampler and placement (two samplers per gripper).
    oracle_min_fraction : float
        An item is liftable by a gripper if at least this fraction of its placements has a
        successful pose (the thesis: "along most locations").
    position_error_m, angle_error_deg : float
        Robot imprecision of the trials (mean position error, mean angle error).
    robot_planners : tuple of str
        Planners whose grasps go through Baxter's reachability filter.
    compare_items : tuple of str, optional
        Items of the AGILE-vs-HAF comparison; default: Table 4.1's Pincher items plus HAF's Table 4.7 items.
    clutter : bool
        Include the clutter and stow results (:mod:`graspkit.experiments.clutter_stow`).
    clutter_items, clutter_rounds : int
        Items per tote and totes per policy of the clutter-removal protocol.
    stow_runs : int
        15-minute stow runs per policy.
    stages : tuple of str
        What to measure: a subset of :data:`STAGES` (``oracle``, ``strategies``, ``comparison``,
        ``clutter``); with :func:`merge_results` one stage can be re-measured into a saved run.
    obstacles : bool
        The trials pass the planners ``obstacles=``, the rest of the rendered frame
        (:func:`graspkit.evaluate.trials.frame_obstacles`).
    future_items : tuple of str, optional
        Isolated items of the ``future`` stage (AGILE vs HAF with ``wide``,
        :mod:`graspkit.experiments.future`); default the ``wide``-compatible ones among ``items``.
    future_attempts : int, optional
        Attempts per item of the ``future`` stage (default ``attempts``).
    future_totes : int
        Totes per planner and robot judge of the ``future`` stage's clutter run (0: none).
    future_tote_items : int or (int, int)
        Items per tote (a range: each tote draws its count).
    future_max_picks : int, optional
        Cap on the picks per tote (default the harness's, ``2 * items + 2``).

    References
    ----------
    Thesis sections 4.1.1 and 4.1.3.
    """

    seed: int = 0
    attempts: int = 10
    items: tuple[str, ...] | None = None
    quick: bool = False
    oracle_placements: int = 6
    oracle_candidates: int = 200
    oracle_min_fraction: float = 0.5
    position_error_m: float = 0.01
    angle_error_deg: float = 1.0
    robot_planners: tuple[str, ...] = ROBOT_PLANNERS
    compare_items: tuple[str, ...] | None = None
    clutter: bool = True
    clutter_items: int = 5
    clutter_rounds: int = 10
    stow_runs: int = 2
    stages: tuple[str, ...] = STAGES
    obstacles: bool = True
    future_items: tuple[str, ...] | None = None
    future_attempts: int | None = None
    future_totes: int = 3
    future_tote_items: Any = (6, 10)
    future_max_picks: int | None = None

    def __post_init__(self) -> None:
        bad = [st for st in self.stages if st not in STAGES]
        if bad or not self.stages:
            raise InvalidParameterError(f"stages must be a non-empty subset of {STAGES}, got {self.stages!r}")
        if not isinstance(self.attempts, (int, np.integer)) or self.attempts < 1:
            raise InvalidParameterError(f"attempts must be a positive integer, got {self.attempts!r}")
        if self.oracle_placements < 1 or self.oracle_candidates < 1:
            raise InvalidParameterError(
                f"oracle_placements and oracle_candidates must be >= 1, got {self.oracle_placements}, "
                f"{self.oracle_candidates}")
        if not 0.0 < self.oracle_min_fraction <= 1.0:
            raise InvalidParameterError(f"oracle_min_fraction must be in (0, 1], got {self.oracle_min_fraction}")
        if self.future_attempts is not None and (not isinstance(self.future_attempts, (int, np.integer))
                                                 or self.future_attempts < 1):
            raise InvalidParameterError(f"future_attempts must be a positive integer or None, got {self.future_attempts!r}")
        if not isinstance(self.future_totes, (int, np.integer)) or self.future_totes < 0:
            raise InvalidParameterError(f"future_totes must be an integer >= 0, got {self.future_totes!r}")


def quick_params(seed: int = 0, items: Sequence[str] | None = None, attempts: int = 2) -> ExperimentParams:
    """The CI mode: 3 items (:data:`QUICK_ITEMS`), at most 2 attempts, a small oracle, no clutter.

    The ``future`` stage runs 1 attempt on the first ``wide`` item and 1 tote of 3 items, at most 2 picks.
    """
    return ExperimentParams(seed=seed, attempts=min(int(attempts), 2), items=tuple(items or QUICK_ITEMS)[:3],
                            quick=True, oracle_placements=2, oracle_candidates=40, clutter=False,
                            future_attempts=1, future_totes=1, future_tote_items=3, future_max_picks=2)


@dataclass
class ExperimentResults:
    """Everything one run measured (JSON-ready through :meth:`to_dict`)."""

    params: ExperimentParams
    oracle: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    trials: dict[str, Any] = field(default_factory=dict)          # strategy label -> TrialResults
    planner_calls: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    availability: dict[str, str] = field(default_factory=dict)   # planner -> "" or why unavailable
    comparison: dict[str, Any] = field(default_factory=dict)      # "HAF"/"AGILE" -> TrialResults
    combined: dict[str, dict[str, Any]] = field(default_factory=dict)
    table: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    table_notes: dict[str, str] = field(default_factory=dict)
    selector: dict[str, Any] = field(default_factory=dict)
    clutter: dict[str, Any] = field(default_factory=dict)
    future: dict[str, Any] = field(default_factory=dict)          # the future stage (graspkit.experiments.future)
    stage_s: dict[str, float] = field(default_factory=dict)
    wall_s: float = 0.0
    versions: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "params": asdict(self.params), "wall_s": self.wall_s, "stage_s": self.stage_s, "versions": self.versions,
            "availability": self.availability, "oracle": self.oracle,
            "trials": {k: v.to_dict() for k, v in self.trials.items()},
            "comparison": {k: v.to_dict() for k, v in self.comparison.items()},
            "planner_calls": self.planner_calls, "combined": self.combined, "table_4_7": self.table,
            "table_4_6": self.table_notes, "selector": self.selector, "clutter": _jsonable(self.clutter),
            "future": _jsonable(self.future), "notes": self.notes,
        }


def load_experiments(path: str | Path) -> ExperimentResults:
    """Read back the ``experiments.json`` that :func:`graspkit.experiments.write_experiments` wrote.

    The pages can then be rewritten without re-running (``graspkit experiments --render-only``).
    """
    from ..evaluate.trials import TrialResults

    d = json.loads(Path(path).read_text())
    prm = dict(d["params"])
    for key in ("items", "robot_planners", "compare_items", "future_items", "future_tote_items"):
        if isinstance(prm.get(key), list):
            prm[key] = tuple(prm[key])
    prm.setdefault("obstacles", False)  # runs saved before the option existed gave the planners none
    known = set(ExperimentParams.__dataclass_fields__)
    res = ExperimentResults(params=ExperimentParams(**{k: v for k, v in prm.items() if k in known}))
    res.oracle = d.get("oracle", {})
    res.trials = {k: TrialResults.from_dict(v) for k, v in d.get("trials", {}).items()}
    res.comparison = {k: TrialResults.from_dict(v) for k, v in d.get("comparison", {}).items()}
    res.planner_calls = d.get("planner_calls", {})
    res.availability = d.get("availability", {})
    res.combined = d.get("combined", {})
    res.table = d.get("table_4_7", {})
    res.table_notes = d.get("table_4_6", {})
    res.selector = d.get("selector", {})
    res.clutter = d.get("clutter", {})
    res.future = d.get("future", {})
    res.stage_s = d.get("stage_s", {})
    res.wall_s = float(d.get("wall_s", 0.0))
    res.versions = d.get("versions", {})
    res.notes = list(d.get("notes", []))
    return res


def merge_results(old: ExperimentResults, new: ExperimentResults) -> ExperimentResults:
    """``old`` with the stages ``new`` measured (``new.params.stages``) replaced by ``new``'s.

    A note with the time and the stages is added, so the pages say which parts were re-measured.
    """
    stages = new.params.stages
    if "oracle" in stages:
        old.oracle = new.oracle
    if "strategies" in stages:
        old.trials = new.trials
        old.combined = new.combined
        for k in [k for k in old.planner_calls if "(comparison)" not in k]:
            del old.planner_calls[k]
        old.planner_calls.update({k: v for k, v in new.planner_calls.items() if "(comparison)" not in k})
    if "comparison" in stages:
        old.comparison = new.comparison
        for k in [k for k in old.planner_calls if "(comparison)" in k]:
            del old.planner_calls[k]
        old.planner_calls.update({k: v for k, v in new.planner_calls.items() if "(comparison)" in k})
    if "clutter" in stages:
        old.clutter = new.clutter
    if "future" in stages:
        old.future = new.future
    old.availability.update(new.availability)
    old.selector = new.selector
    stage_keys = {"oracle": "oracle", "strategies": "strategies", "comparison": "agile_vs_haf", "clutter": "clutter_stow",
                  "future": "future"}
    for st in stages:
        if stage_keys[st] in new.stage_s:
            old.stage_s[f"{stage_keys[st]} (re-measured)"] = new.stage_s[stage_keys[st]]
    def setting(q: ExperimentParams) -> str:
        return (f"imprecision {q.position_error_m * 100:g} cm / {q.angle_error_deg:g} deg, "
                f"obstacles {'on' if q.obstacles else 'off'}")

    kept = [st for st in STAGES if st not in stages and st in old.params.stages]
    if kept and setting(old.params) != setting(new.params):
        old.notes.append(f"the stages kept from the saved run ({', '.join(kept)}) were measured with "
                         f"{setting(old.params)}; the page's settings are those of the re-measured stages")
    old.notes.append(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: re-measured {', '.join(stages)} "
                     f"in {new.wall_s:.0f} s (seed {new.params.seed}, {new.params.attempts} attempts, "
                     f"{setting(new.params)}) with the code and models of that time; planners then: " + ", ".join(
                         f"{k} {'available' if not v else 'unavailable'}" for k, v in new.availability.items()))
    old.params = replace(new.params, stages=tuple(st for st in STAGES if st in stages or st in old.params.stages))
    return old


def _jsonable(obj: Any) -> Any:
    """Best-effort conversion of other modules' results to JSON types."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist() if obj.size <= 1000 else f"<array {obj.shape}>"
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    if hasattr(obj, "to_dict"):
        try:
            return _jsonable(obj.to_dict())
        except Exception:  # noqa: BLE001 - a foreign object's serialiser; fall back to its repr
            pass
    if hasattr(obj, "__dataclass_fields__"):
        return _jsonable({k: getattr(obj, k) for k in obj.__dataclass_fields__})
    return repr(obj)[:500]


# --------------------------------------------------------------------------- planners
def _probe_cloud() -> np.ndarray:
    """A 10 x 6 x 4 cm box top with two sides on a floor patch: every planner can work on it."""
    g = np.linspace(-0.05, 0.05, 21)
    h = np.linspace(-0.03, 0.03, 13)
    top = np.array([(x, y, 0.04) for x in g for y in h])
    side = np.array([(0.05, y, z) for y in h for z in np.linspace(0.0, 0.04, 9)])
    floor = np.array([(x, y, 0.0) for x in np.linspace(-0.1, 0.1, 21) for y in np.linspace(-0.08, 0.08, 17)
                      if abs(x) > 0.06 or abs(y) > 0.04])
    return np.vstack([top, side, floor])


def planner_available(method: str, gripper: str) -> str:
    """``""`` if ``method`` can plan for ``gripper`` here, else why not.

    A missing trained model (:class:`~graspkit.errors.ModelFileError`), an unknown method, or a
    missing package makes a planner unavailable; any other outcome (grasps, or none) means available.
    """
    from ..errors import MissingDependencyError, ModelFileError, UnknownMethodError
    from ..planners import plan_grasps

    try:
        plan_grasps(_probe_cloud(), method=method, gripper=gripper, rng=0)
    except (ModelFileError, UnknownMethodError, MissingDependencyError, ImportError) as exc:
        return f"{type(exc).__name__}: {exc}"
    except GraspkitError:
        return ""
    return ""


def _recording_planner(method: str, calls: list[dict[str, Any]]) -> Callable[..., Any]:
    """``plan_grasps(method)`` that also logs each call's grasp count and approach tilts."""
    from ..planners import plan_grasps

    def planner(cloud: Any, *, gripper: Any, up: np.ndarray, rng: Any, **params: Any) -> Any:
        t0 = time.perf_counter()
        grasps = plan_grasps(cloud, method=method, gripper=gripper, up=up, rng=rng, **params)
        dt = time.perf_counter() - t0
        tilts: list[float] = []
        if len(grasps):
            z = np.asarray(grasps.poses)[:, :3, 2]
            tilts = np.degrees(np.arccos(np.clip(z @ -np.asarray(up, dtype=np.float64), -1.0, 1.0))).round(2).tolist()
        calls.append({"n": len(grasps), "tilt_deg": tilts, "time_s": dt, "reason": grasps.reason if not len(grasps) else ""})
        return grasps

    planner.__name__ = method
    return planner


def _merge(parts: list[Any]) -> Any:
    """One TrialResults from per-item runs of the same strategy."""
    first = parts[0]
    first.records = [r for p in parts for r in p.records]
    first.wall_s = float(sum(p.wall_s for p in parts))
    first.config = dict(first.config, planner_params_per_item={p.items[0]: p.config.get("planner_params", {})
                                                               for p in parts if p.items})
    return first


def _run_strategy(planner: str, gripper: str, items: Sequence[tuple[str, Mapping[str, Any]]], p: ExperimentParams,
                  calls: list[dict[str, Any]], bar: Any) -> Any:
    from ..evaluate.trials import ImprecisionParams, isolated_trials

    noise = ImprecisionParams(position_error_m=p.position_error_m, angle_error_deg=p.angle_error_deg)
    robot = True if planner in p.robot_planners else None
    fn = _recording_planner(planner, calls)
    parts = []
    for item, params in items:
        bar.set_postfix_str(f"{planner}+{gripper}: {item}")
        res = isolated_trials(fn, [item], gripper, p.attempts, rng=p.seed, robot=robot, noise=noise,
                              planner_params=dict(params), obstacles=p.obstacles, progress=False)
        res.planner = planner
        parts.append(res)
        bar.update(p.attempts)
    return _merge(parts)


def strategy_items(table: Any, planner: str, gripper: str, items: Sequence[str] | None = None
                   ) -> list[tuple[str, dict[str, Any], int]]:
    """Items of ``table`` that list ``planner+gripper``: ``(item, params, priority)``, table order."""
    out = []
    for name in table.items:
        if items is not None and name not in items:
            continue
        for s in table.strategies(name):
            if s.planner == planner and s.gripper == gripper:
                out.append((name, dict(s.params), s.priority))
                break
    return out


# --------------------------------------------------------------------------- combined scheme
def combine_strategies(order: Mapping[str, Sequence[str]], outcomes: Mapping[str, Mapping[str, Sequence[bool]]],
                       tries: int = 2) -> dict[str, dict[str, Any]]:
    """The thesis's "try twice": per attempt, the first strategy, then the next on failure.

    Parameters
    ----------
    order : dict
        ``{item: [strategy labels in Table 4.7 priority order]}``.
    outcomes : dict
        ``{strategy label: {item: [success of attempt 0, 1, ...]}}``.
    tries : int
        Strategies executed at most per attempt (the thesis: 2).

    Returns
    -------
    dict
        ``{item: {"strategies", "first", "combined" (% of attempts), "picked_once" (bool), "used"
        ({label: attempts it succeeded}), "attempts"}}``; items whose strategies have no outcomes are left out.
    """
    out: dict[str, dict[str, Any]] = {}
    for item, labels in order.items():
        runs = [(lab, list(outcomes[lab][item])) for lab in labels[:tries] if item in outcomes.get(lab, {})]
        if not runs:
            continue
        n = min(len(r) for _, r in runs)
        used = {lab: 0 for lab, _ in runs}
        ok = np.zeros(n, dtype=bool)
        for k in range(n):
            for lab, r in runs:
                if r[k]:
                    ok[k] = True
                    used[lab] += 1
                    break
        first = np.asarray(runs[0][1][:n], dtype=bool)
        out[item] = {"strategies": [lab for lab, _ in runs], "first": 100.0 * float(first.mean()),
                     "combined": 100.0 * float(ok.mean()), "picked_once": bool(ok.any()), "used": used, "attempts": n}
    return out


# --------------------------------------------------------------------------- selector, clutter, stow
def selector_summary() -> dict[str, Any]:
    """The shipped selector's sidecar (``graspkit/data/selector.json``), or why it is absent."""
    from importlib import resources

    base = resources.files("graspkit") / "data"
    npz, side = base / "selector.npz", base / "selector.json"
    if not (npz.is_file() and side.is_file()):
        return {"present": False, "why": "graspkit/data/selector.npz and its selector.json sidecar are absent"}
    try:
        doc = json.loads(side.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        return {"present": False, "why": f"selector.json unreadable: {exc}"}
    return {"present": True, "sidecar": doc}


# --------------------------------------------------------------------------- the run
def _oracle_task(p: ExperimentParams, task: tuple[str, str]) -> dict[str, Any]:
    """One (item, gripper) of the Table 4.1 oracle, seeded by ``(seed, item, gripper)`` alone."""
    n, gr = task
    rng = np.random.default_rng([p.seed, zlib.crc32(n.encode()), zlib.crc32(gr.encode())])
    return oracle_item(n, gr, placements=p.oracle_placements, candidates=p.oracle_candidates,
                       min_fraction=p.oracle_min_fraction, rng=rng)


def run_experiments(params: ExperimentParams | None = None, *, progress: bool | None = None, workers: int = 1,
                    scheduler: Any = None) -> ExperimentResults:
    """Measure everything of the chapter 4 reproduction.

    Parameters
    ----------
    params : ExperimentParams, optional
        Defaults: seed 0, 10 attempts, all 40 items.
    progress : bool, optional
        Show a tqdm bar (default: when stderr is a terminal).
    workers : int
        Local worker processes of the Table 4.1 oracle (1: this process).
    scheduler : None, str or dask.distributed.Client
        Run the Table 4.1 oracle on a Dask cluster (see :func:`graspkit.parallel.run_tasks`).
        Each oracle task is seeded by ``(seed, item, gripper)``, so the table is the same on any executor.

    Returns
    -------
    ExperimentResults

    References
    ----------
    Thesis chapter 4.
    """
    import sys

    from tqdm.auto import tqdm

    from ..scene.catalog import load_catalog
    from ..strategy import Picker, StrategyTable

    p = params or ExperimentParams()
    t_start = time.perf_counter()
    catalog = load_catalog()
    table = StrategyTable.default()
    names = list(p.items) if p.items is not None else [n for n in table.items if n in catalog]
    for n in names:
        if n not in catalog:
            from ..errors import UnknownItemError

            raise UnknownItemError(f"item {n!r} is not in the catalog")
    res = ExperimentResults(params=p)
    res.table = {n: [s.to_dict() for s in table.strategies(n)] for n in names if n in table}
    res.table_notes = {n: table.no_grasp_reason(n) for n in names if n in table and table.no_grasp_reason(n)}
    res.versions = _versions()

    # which strategies and planners can run
    plan_items = {f"{pl}+{gr}": strategy_items(table, pl, gr, names) for pl, gr in STRATEGIES}
    comp_items = list(p.compare_items) if p.compare_items is not None else [
        n for n in names if catalog[n].pincher or (n in table and any(s.planner == "haf" for s in table.strategies(n)))]
    for planner in ("cna", "haf", "agile"):
        res.availability[planner] = planner_available(planner, "pincher" if planner != "cna" else "vacuum")
    oracle_grippers = ("pincher", "vacuum")
    total = (sum(len(v) for v in plan_items.values()) * p.attempts * ("strategies" in p.stages)
             + len(names) * len(oracle_grippers) * ("oracle" in p.stages)
             + len(comp_items) * p.attempts * 2 * ("comparison" in p.stages))
    if progress is None:
        progress = sys.stderr.isatty()
    with tqdm(total=total, disable=not progress, desc="chapter 4", unit="step") as bar:
        # Table 4.1 oracle
        t0 = time.perf_counter()
        if "oracle" in p.stages:
            from ..parallel import run_tasks

            tasks = [(n, gr) for n in names for gr in oracle_grippers]
            bar.set_postfix_str("oracle")
            found = run_tasks(_oracle_task, tasks, shared=p, workers=workers, scheduler=scheduler,
                              on_done=lambda i, r: bar.update(1))
            for (n, gr), r in zip(tasks, found):
                res.oracle.setdefault(n, {})[gr] = r
        res.stage_s["oracle"] = time.perf_counter() - t0

        # Tables 4.3-4.5
        t0 = time.perf_counter()
        for (pl, gr) in (STRATEGIES if "strategies" in p.stages else ()):
            key = f"{pl}+{gr}"
            items = [(n, prm) for n, prm, _ in plan_items[key]]
            if not items:
                continue
            if res.availability.get(pl):
                bar.update(len(items) * p.attempts)
                continue
            calls = res.planner_calls.setdefault(key, [])
            res.trials[key] = _run_strategy(pl, gr, items, p, calls, bar)
        res.stage_s["strategies"] = time.perf_counter() - t0

        # AGILE vs HAF on the same items, both with the robot filter
        t0 = time.perf_counter()
        for pl in (("haf", "agile") if "comparison" in p.stages else ()):
            label = pl.upper()
            if res.availability.get(pl) or not comp_items:
                bar.update(len(comp_items) * p.attempts)
                continue
            have = res.trials.get("haf+pincher") if pl == "haf" else None
            reuse = {} if have is None else {it: [r for r in have.records if r.item == it] for it in have.items}
            todo = [n for n in comp_items if n not in reuse]
            calls = res.planner_calls.setdefault(f"{pl}+pincher (comparison)", [])
            if pl == "haf" and have is not None:
                calls.extend(res.planner_calls.get("haf+pincher", []))
            bar.update((len(comp_items) - len(todo)) * p.attempts)
            parts = [_run_strategy(pl, "pincher", [(n, {})], p, calls, bar) for n in todo]
            if have is not None and pl == "haf":
                import copy

                base = copy.deepcopy(have)
                base.records = [r for it in comp_items if it in reuse for r in reuse[it]]
                parts = [base] + parts
            parts = [x for x in parts if x.records]
            if parts:
                merged = _merge(parts)
                order = {n: i for i, n in enumerate(comp_items)}
                merged.records.sort(key=lambda r: (order.get(r.item, 1 << 30), r.attempt))
                res.comparison[label] = merged
        res.stage_s["agile_vs_haf"] = time.perf_counter() - t0

    # combined scheme, in the Picker's order (Table 4.7 priorities)
    picker = Picker(table)
    order = {}
    for n in names:
        if n in table and table.strategies(n):
            order[n] = [s.label for s in picker.strategies_for(np.zeros((1, 3)), n)]
    outcomes = {lab: {it: [r.success for r in tr.records if r.item == it] for it in tr.items}
                for lab, tr in res.trials.items()}
    res.combined = combine_strategies(order, outcomes, tries=2)
    res.selector = selector_summary()
    if p.clutter and "clutter" in p.stages:
        from .clutter_stow import clutter_and_stow

        t0 = time.perf_counter()
        with tqdm(total=None, disable=not progress, desc="clutter and stow", unit="policy") as bar2:
            res.clutter = clutter_and_stow(p, bar2)
        res.stage_s["clutter_stow"] = time.perf_counter() - t0
    elif p.quick:
        res.clutter = {"skipped": "quick mode (clutter and stow are not run)"}
    else:
        res.clutter = {"skipped": "not requested (clutter stage off)"}
    if "future" in p.stages:
        from .future import run_future

        t0 = time.perf_counter()
        with tqdm(total=None, disable=not progress, desc="AGILE vs HAF, wide", unit="run") as bar3:
            res.future = run_future(p, lambda label: (bar3.set_postfix_str(label), bar3.update(1)))
        res.stage_s["future"] = time.perf_counter() - t0
    res.wall_s = time.perf_counter() - t_start
    return res


def _versions() -> dict[str, str]:
    import platform

    out = {"python": platform.python_version(), "numpy": np.__version__}
    try:
        from importlib.metadata import version

        out["graspkit"] = version("graspkit")
    except Exception:  # noqa: BLE001 - metadata may be missing in a source tree
        out["graspkit"] = "unknown"
    return out


def with_overrides(p: ExperimentParams, **kw: Any) -> ExperimentParams:
    """A copy of ``p`` with fields replaced (None values are ignored)."""
    return replace(p, **{k: v for k, v in kw.items() if v is not None})
