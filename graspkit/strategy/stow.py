"""Tote-emptying and the ARC'17 stow task, in simulation.

Two experiments share one pick step (:func:`execute_pick`): render the tote, let a *policy* plan,
take its best grasp, find which item that grasp actually touches, judge grasp-and-lift with the
outcome model under robot imprecision, and remove the item when it was lifted.

* :func:`clear_tote` is VGN's clutter-removal protocol (Breyer et al., CoRL 2020): a round drops
  ``n_items`` items into the tote and repeats the pick step until the tote is empty, no grasp is
  found, or two attempts fail in a row.  It reports the pick success rate, the % of items cleared
  and the planning time per pick.
* :func:`stow_task` is the ARC'17 stow task (thesis section 1.1.3): 20 items in a jumble, 15
  minutes of robot time.  Every attempt costs the policy's measured planning time plus a motion
  time (:class:`MotionModel`); the run counts the items stowed when the time is up.

Policies
--------
:class:`CloudPolicy` plans on the whole tote cloud (``"clutter"``, ``"haf"``, ``"agile"``, or any
registered method).  :class:`PickerPolicy` is the thesis's pipeline: the vision pipeline hands over
the segment of the most visible item (with leakage), and a :class:`~graspkit.strategy.Picker` runs
that item's strategies (Table 4.7 with the item's name, or the learned selector without it).

References
----------
Thesis section 1.1.3 (stow task: 20 items, 15 minutes), section 4.1.3 (the segment as the vision
pipeline gives it), Table 4.7, section 6.2 (clutter); Breyer et al., "Volumetric Grasping Network",
CoRL 2020 (clutter-removal protocol).
"""

from __future__ import annotations

import json
import logging
import time
import zlib
from dataclasses import asdict, dataclass, field
from typing import Any, Mapping, Protocol, Sequence

import numpy as np

from ..errors import GraspkitError, InvalidParameterError, ModelFileError, UnknownMethodError
from ..grasp import Grasps
from .._validate import as_rng

__all__ = [
    "MotionModel", "Policy", "CloudPolicy", "PickerPolicy", "PickRecord", "execute_pick", "touched_item",
    "ClutterResults", "clear_tote", "StowRun", "StowResults", "stow_task", "default_policies",
    "draw_items", "ClutterStowReport", "run_clutter_stow", "clutter_markdown", "stow_markdown",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MotionModel:
    """Robot time of one pick attempt, besides planning (s).

    Parameters
    ----------
    success_s : float
        A successful pick-and-place.  20 s: on the thesis's Baxter an attempt is a move to the
        pre-grasp 10 cm above the item, a guarded approach, the grasp, a 10 cm lift, a transfer of
        about 1 m to the storage system, the release and the return.  Baxter's arms were run at
        a fraction of their 1.5 m/s top speed near the tote; about 4 s per large move, 2-3 s per
        guarded approach / lift and 1-2 s to build and check the vacuum seal or close the
        Pincher give 15-20 s.  The ARC'17 stow budget (20 items in 15 minutes = 45 s per item
        for vision, planning, motion and recovery) is consistent with it.
    failure_s : float
        A failed attempt: pre-grasp, approach, grasp, lift, detection of the failure and the move
        back to the camera pose, without the transfer: 12 s.
    perception_s : float
        Capturing and segmenting a frame before planning (0 s: not counted; only the planner's
        measured time is charged).

    References
    ----------
    Thesis section 1.1.3 (stow task), section 3.2 (Baxter); docs/experiments.md.
    """

    success_s: float = 20.0
    failure_s: float = 12.0
    perception_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("success_s", "failure_s", "perception_s"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidParameterError(f"MotionModel.{name} must be finite and >= 0 s, got {v!r}")


class Policy(Protocol):
    """Anything that plans one pick from a rendered tote."""

    name: str

    def plan(self, frame: Any, scene: Any, rng: np.random.Generator,
             exclude: Sequence[Any] = ()) -> tuple[Grasps, dict[str, Any]]: ...


def _gripper_of(grasps: Grasps, i: int = 0) -> str:
    g = grasps.meta.get("gripper")
    if g is not None and len(g) > i and isinstance(g[i], str):
        return str(g[i])
    return grasps.gripper


@dataclass
class CloudPolicy:
    """Plan on the whole tote cloud with one method (no segmentation).

    Parameters
    ----------
    method : str
        ``"clutter"`` (CNA per surface, optionally with HAF / AGILE), ``"haf"``, ``"agile"``...
    gripper : str
        Gripper for the method (``"mixed"`` choices are given by ``params["grippers"]``).
    params : dict
        Method parameters, e.g. ``{"grippers": ("vacuum", "pincher")}`` for clutter mode.
    cautious : dict
        Clutter-mode parameters used right after a failed attempt (e.g. ``{"weight_score": 0.9,
        "weight_height": 0.1}``: the planner's own confidence over the height in the pile, since a
        second failure in a row ends a round).
    name : str
        Label in reports; default ``method+gripper``.
    taboo_radius : float
        When ``exclude`` holds failed attempts, grasps of the same gripper within this distance (m)
        of a failed spot are dropped (clutter mode instead gets the spots as ``avoid`` and rules
        out the gripper on the surface that contains the spot): the robot does not try the same spot with the same gripper
        again (a real cup knows it did not seal, the Pincher that it closed on nothing).
    """

    method: str
    gripper: str = "vacuum"
    params: Mapping[str, Any] = field(default_factory=dict)
    name: str = ""
    taboo_radius: float = 0.06
    cautious: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.name:
            grippers = self.params.get("grippers")
            g = "+".join(grippers) if grippers else self.gripper
            planners = self.params.get("planners")
            m = self.method if not planners else f"{self.method}[{'+'.join(planners)}]"
            self.name = f"{m}:{g}"

    def plan(self, frame: Any, scene: Any, rng: np.random.Generator,
             exclude: Sequence[Any] = ()) -> tuple[Grasps, dict[str, Any]]:
        from ..cloud.types import Cloud
        from ..planners import plan_grasps

        pts = frame.cloud.points
        cloud = Cloud(pts[np.isfinite(pts).all(axis=1)])
        t0 = time.perf_counter()
        params = dict(self.params)
        taboo = [e for e in exclude if isinstance(e, Mapping) and e.get("position") is not None]
        if self.method != "clutter":
            params.pop("grippers", None)
        elif taboo:  # clutter mode rules out the failed gripper on the failed surface itself
            params["avoid"] = tuple((tuple(np.asarray(e["position"], dtype=float)), str(e.get("gripper", "")))
                                    for e in taboo)
            if exclude and isinstance(exclude[-1], Mapping) and exclude[-1].get("last"):
                params.update(self.cautious)  # the previous attempt failed: play safe
            taboo = []
        try:
            grasps = plan_grasps(cloud, method=self.method, gripper=self.gripper, rng=rng, **params)
        except (ModelFileError, UnknownMethodError):
            raise
        except GraspkitError as exc:
            grasps = Grasps.empty(f"planner error: {exc}")
        dt = time.perf_counter() - t0
        skipped = grasps.info.get("skipped") or {}
        planners = tuple(params.get("planners", ())) if self.method == "clutter" else ()
        if not len(grasps) and planners and all(p in skipped for p in planners):
            raise ModelFileError("; ".join(f"{k}: {v}" for k, v in skipped.items()))
        if taboo and len(grasps):
            pos = np.stack([np.asarray(e["position"], dtype=np.float64) for e in taboo])
            grip = np.array([str(e.get("gripper", "")) for e in taboo], dtype=object)
            mine = np.array([_gripper_of(grasps, i) for i in range(len(grasps))], dtype=object)
            near = np.linalg.norm(grasps.positions[:, None, :] - pos[None], axis=2) <= self.taboo_radius
            same = mine[:, None] == grip[None, :]
            kept = grasps.filter(~np.any(near & same, axis=1))
            grasps = kept if len(kept) else Grasps.empty("every grasp is at a spot that failed before")
        return grasps, {"planner_s": dt, "item_hint": None}


@dataclass
class PickerPolicy:
    """The thesis's pipeline: the vision pipeline's segment of the most visible item, then a Picker.

    Parameters
    ----------
    picker : Picker
        Strategies per item (Table 4.7) and/or a learned selector.
    use_names : bool
        Give the Picker the item's name (the vision pipeline recognised it); False = ``item=None``
        (the Picker's selector chooses).
    leakage_px : int
        Segmentation leakage (pixels of neighbours at the mask border).
    name : str
        Label in reports.
    max_items : int
        Most visible items offered to the Picker per attempt (an item with no strategy, Table 4.6,
        is passed over for the next).
    """

    picker: Any
    use_names: bool = True
    leakage_px: int = 2
    name: str = "picker"
    max_items: int = 4

    def plan(self, frame: Any, scene: Any, rng: np.random.Generator,
             exclude: Sequence[Any] = ()) -> tuple[Grasps, dict[str, Any]]:
        from ..scene import segment

        labels = frame.cloud.fields["label"].reshape(-1)
        present = {it.label: it for it in scene.items}
        counts = np.bincount(labels[labels > 0], minlength=max(present, default=0) + 1)
        order = [int(lab) for lab in np.argsort(-counts, kind="stable") if counts[lab] > 0 and lab in present]
        failed: dict[int, set[str]] = {}
        for e in exclude:
            if isinstance(e, Mapping) and e.get("label") is not None:
                failed.setdefault(int(e["label"]), set()).add(str(e.get("strategy", "")))
        total = 0.0
        last = Grasps.empty("no item visible")
        for lab in order[: self.max_items]:
            item = present[lab]
            try:
                seg = segment(frame, lab, leakage_px=self.leakage_px, rng=rng)
            except GraspkitError:
                continue
            if len(seg) < 10:
                continue
            t0 = time.perf_counter()
            try:
                picker = self._without(failed.get(lab, set()), item.name, seg)
                if picker is None:  # every strategy of this item failed already: the next item
                    continue
                plan = picker.plan(seg, item=item.name if self.use_names else None)
                grasps = plan.grasps
                if len(grasps) and plan.strategy is not None:
                    grasps.info["strategy"] = plan.strategy.label
            except GraspkitError as exc:
                grasps = Grasps.empty(f"picker error: {exc}")
            total += time.perf_counter() - t0
            if len(grasps):
                return grasps, {"planner_s": total, "item_hint": lab, "strategy": grasps.info.get("strategy", "")}
            last = grasps
        return last, {"planner_s": total, "item_hint": None}

    def _without(self, failed: set[str], name: str, seg: Any) -> Any:
        """The Picker without the strategies that already failed on this item (thesis: 2nd priority next)."""
        if not failed:
            return self.picker
        from .picker import Picker

        if self.use_names:
            try:
                left = [st for st in self.picker.table.strategies(name) if st.label not in failed]
            except GraspkitError:
                return self.picker
            if not left:
                return None
            return Picker(self.picker.table.with_item(name, left), selector=self.picker.selector,
                          reachability=self.picker.reachability, up=self.picker.up, rng=self.picker.rng)
        left = [st for st in self.picker.strategies_for(seg, None) if st.label not in failed]
        if not left:
            return None
        return Picker(self.picker.table, selector=_Fixed(left), reachability=self.picker.reachability,
                      up=self.picker.up, rng=self.picker.rng)


@dataclass
class _Unavailable:
    """A policy that cannot run (e.g. its model is not trained): reported as skipped."""

    name: str
    why: str

    def plan(self, frame: Any, scene: Any, rng: np.random.Generator,
             exclude: Sequence[Any] = ()) -> tuple[Grasps, dict[str, Any]]:
        raise ModelFileError(self.why)


@dataclass
class _Fixed:
    """A selector that returns a fixed strategy order."""

    order: list[Any]

    def rank(self, points: Any) -> list[Any]:
        return list(self.order)


def touched_item(scene: Any, frame: Any, pose: np.ndarray, *, search_radius: float = 0.03) -> int | None:
    """Index in ``scene.items`` of the item a grasp pose touches, or None (tote / nothing).

    A ray from 5 cm behind the tool centre point along the approach is cast through the scene; the
    first item it hits is the target.  When it hits only the tote or nothing, the labelled point of
    the rendered cloud nearest the tool centre point within ``search_radius`` decides.

    Parameters
    ----------
    scene : graspkit.scene.Scene
    frame : graspkit.scene.Render
    pose : (4, 4) float
        Tool pose in the world frame.
    search_radius : float
        Fallback radius (m).
    """
    from ..evaluate.world import _intersector

    mesh, face_labels = scene.combined()
    key = "_clutter_engine"
    engine = scene._cache.get(key) if hasattr(scene, "_cache") else None
    if engine is None:
        engine = _intersector(mesh)
        if hasattr(scene, "_cache"):
            scene._cache[key] = engine
    pos, approach = pose[:3, 3], pose[:3, 2]
    origin = pos - 0.05 * approach
    tri = np.asarray(engine.intersects_first(origin[None], approach[None]), dtype=np.int64)[0]
    by_label = {it.label: j for j, it in enumerate(scene.items)}
    if tri >= 0 and int(face_labels[tri]) in by_label:
        return by_label[int(face_labels[tri])]
    pts = frame.cloud.points.reshape(-1, 3)
    lab = frame.cloud.fields["label"].reshape(-1)
    ok = np.isfinite(pts).all(axis=1) & (lab > 0)
    if not ok.any():
        return None
    d = np.linalg.norm(np.where(ok[:, None], pts, np.inf) - pos, axis=1)
    j = int(np.argmin(d))
    if d[j] > search_radius or int(lab[j]) not in by_label:
        return None
    return by_label[int(lab[j])]


@dataclass
class PickRecord:
    """One pick attempt of a tote-emptying or stow run."""

    run: int
    attempt: int
    n_left: int
    success: bool
    reason: str
    detail: str
    item: str
    gripper: str
    source: str
    planner_s: float
    robot_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def execute_pick(scene: Any, frame: Any, grasps: Grasps, *, rng: np.random.Generator,
                 imprecision: Any = None, params: Any = None) -> tuple[bool, int | None, str, str, str]:
    """Judge a policy's best grasp on the item it touches.

    Returns
    -------
    success : bool
    index : int or None
        ``scene.items`` index of the touched item.
    reason, detail : str
        Thesis failure category and the model's detail ("" on success).
    gripper : str
    """
    from ..evaluate import reasons as R
    from ..evaluate.outcome import OutcomeParams, evaluate_poses
    from ..evaluate.trials import ImprecisionParams, perturb_poses
    from ..evaluate.world import make_world

    imprecision = ImprecisionParams() if imprecision is None else imprecision
    params = params or OutcomeParams()
    best = grasps.poses[0]
    gripper = _gripper_of(grasps, 0)
    idx = touched_item(scene, frame, best)
    if idx is None:
        return False, None, R.NOT_FEASIBLE, "the grasp touches no item (tote or empty space)", gripper
    executed = perturb_poses(best, imprecision, rng) if imprecision.enabled else best.copy()
    world = make_world(scene=scene, item_index=idx, label_radius=params.label_radius)
    out = evaluate_poses(world, np.stack([best, executed]), gripper, params)
    nominal, done = out.outcome(0), out.outcome(1)
    if done.success:
        return True, idx, "", "", gripper
    if nominal.success:
        return False, idx, R.IMPRECISION, f"executed pose fails: {done.detail}", gripper
    return False, idx, nominal.reason, nominal.detail, gripper


def _memory(grasps: Grasps, info: Mapping[str, Any], gripper: str) -> dict[str, Any]:
    """What the robot remembers of a failed attempt: the spot, the gripper, the item and strategy tried.

    ``last`` is True while it is the most recent attempt (cleared after a success).
    """
    return {"position": grasps.positions[0].copy(), "gripper": gripper, "label": info.get("item_hint"),
            "strategy": info.get("strategy") or f"{grasps.method}+{gripper}", "last": True}


def _forget_last(exclude: list[Any]) -> None:
    for e in exclude:
        if isinstance(e, dict):
            e["last"] = False


def draw_items(n: int, rng: np.random.Generator, pool: str | Sequence[str] = "graspable") -> list[str]:
    """``n`` distinct catalog items: from the graspable ones (not in thesis Table 4.6), all, or a list."""
    from ..scene import load_catalog

    if isinstance(pool, str):
        cat = load_catalog()
        if pool == "graspable":
            names = sorted(k for k, s in cat.items() if s.graspable)
        elif pool == "all":
            names = sorted(cat)
        else:
            raise InvalidParameterError(f"pool must be 'graspable', 'all' or a list of names, got {pool!r}")
    else:
        names = list(pool)
    if not 1 <= n <= len(names):
        raise InvalidParameterError(f"n_items must be in [1, {len(names)}] for this pool, got {n}")
    return [names[i] for i in rng.choice(len(names), size=n, replace=False)]


def _run_rngs(seed: int, run: int, name: str) -> tuple[np.random.Generator, np.random.Generator]:
    """(scene stream, per-attempt stream): scenes depend on (seed, run) only, so all policies see the same totes."""
    scene_rng = np.random.default_rng(np.random.SeedSequence([seed, run, 7]))
    attempt_rng = np.random.default_rng(np.random.SeedSequence([seed, run, zlib.crc32(name.encode())]))
    return scene_rng, attempt_rng


def _seed_of(rng: None | int | np.random.Generator) -> int:
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(0, 2**31 - 1))
    if rng is None:
        return int(np.random.SeedSequence().entropy % (2**31 - 1))
    return int(rng)


def _policy_name(policy: Any) -> str:
    return str(getattr(policy, "name", type(policy).__name__))


def _as_policy(p: Any) -> Any:
    if isinstance(p, str):
        return CloudPolicy(p, gripper="vacuum" if p in ("clutter", "cna") else "pincher")
    if hasattr(p, "plan") and hasattr(p, "table"):  # a bare Picker
        return PickerPolicy(p, name="picker")
    return p


# -- tote emptying ----------------------------------------------------------------------------
@dataclass
class ClutterResults:
    """Results of :func:`clear_tote` for one policy.

    Attributes
    ----------
    policy : str
    n_items, rounds, seed : int
    records : list of PickRecord
    cleared : list of int
        Items removed per round.
    round_end : list of str
        Why each round ended (``"empty"``, ``"no grasp"``, ``"two failures"``, ``"attempt limit"``).
    wall_s : float
    skipped : str
        Non-empty when the policy could not run at all (e.g. a model file is missing).
    """

    policy: str
    n_items: int
    rounds: int
    seed: int
    records: list[PickRecord] = field(default_factory=list)
    cleared: list[int] = field(default_factory=list)
    round_end: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    skipped: str = ""

    @property
    def attempts(self) -> int:
        return len(self.records)

    @property
    def success_rate(self) -> float:
        """Picks that lifted their item, % of attempts."""
        return 100.0 * sum(r.success for r in self.records) / max(len(self.records), 1)

    @property
    def percent_cleared(self) -> float:
        """Items removed, % of the items dropped into the totes."""
        return 100.0 * sum(self.cleared) / max(self.n_items * len(self.cleared), 1)

    @property
    def planning_s(self) -> float:
        """Mean planning time per attempt (s)."""
        return float(np.mean([r.planner_s for r in self.records])) if self.records else float("nan")

    def reason_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.records:
            if not r.success:
                out[r.reason] = out.get(r.reason, 0) + 1
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))

    def gripper_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.records:
            if r.gripper:
                out[r.gripper] = out.get(r.gripper, 0) + 1
        return out

    def summary(self) -> dict[str, Any]:
        return {"policy": self.policy, "n_items": self.n_items, "rounds": len(self.cleared), "seed": self.seed,
                "attempts": self.attempts, "success_rate": round(self.success_rate, 1),
                "percent_cleared": round(self.percent_cleared, 1),
                "planning_s": None if not self.records else round(self.planning_s, 3),
                "round_end": {k: self.round_end.count(k) for k in sorted(set(self.round_end))},
                "failures": self.reason_counts(), "grippers": self.gripper_counts(),
                "wall_s": round(self.wall_s, 1), "skipped": self.skipped}

    def to_dict(self) -> dict[str, Any]:
        return {**self.summary(), "cleared": list(self.cleared), "round_end_list": list(self.round_end),
                "records": [r.to_dict() for r in self.records]}

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    def to_markdown(self) -> str:
        return clutter_markdown([self])


def clutter_markdown(results: Sequence[ClutterResults]) -> str:
    """One markdown table row per policy: success rate, % cleared, planning time, round ends."""
    lines = ["| Policy | Rounds x items | Attempts | Pick success % | Items cleared % | Planning s / pick "
             "| Round ends | Main failures |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.skipped:
            lines.append(f"| {r.policy} | - | - | - | - | - | skipped: {r.skipped} | - |")
            continue
        s = r.summary()
        ends = ", ".join(f"{k} {v}" for k, v in s["round_end"].items())
        fails = ", ".join(f"{k} {v}" for k, v in list(s["failures"].items())[:3]) or "-"
        lines.append(f"| {r.policy} | {len(r.cleared)} x {r.n_items} | {r.attempts} | {r.success_rate:.1f} "
                     f"| {r.percent_cleared:.1f} | {r.planning_s:.2f} | {ends} | {fails} |")
    return "\n".join(lines) + "\n"


def clear_tote(
    planner_or_picker: Any,
    n_items: int = 5,
    *,
    rounds: int = 10,
    rng: None | int | np.random.Generator = None,
    imprecision: Any = None,
    outcome_params: Any = None,
    pool: str | Sequence[str] = "graspable",
    max_attempts: int | None = None,
    camera: Any = None,
    memory: bool = True,
) -> ClutterResults:
    """VGN's clutter-removal protocol with a policy on rendered totes.

    Parameters
    ----------
    planner_or_picker : str, CloudPolicy, PickerPolicy, Picker or Policy
        A method name (``"clutter"``, ``"haf"``...; planned on the whole cloud), a policy object, or a
        :class:`~graspkit.strategy.Picker` (thesis pipeline on the most visible item's segment).
    n_items : int
        Items dropped into the tote per round.
    rounds : int
        Number of totes.
    rng : None, int or Generator
        Seed; round ``k``'s tote depends only on (seed, k), so every policy sees the same totes.
    imprecision : graspkit.evaluate.ImprecisionParams, optional
        Robot imprecision (default 1 cm, 1 deg).
    outcome_params : graspkit.evaluate.OutcomeParams, optional
    pool : "graspable", "all" or list of str
        Items to draw from (default: the 33 the thesis gives a strategy, Table 4.6 excluded).
    max_attempts : int, optional
        Safety cap per round (default ``2 * n_items + 2``).
    camera : graspkit.scene.Camera, optional
    memory : bool
        The robot remembers its last 10 failed attempts of the round (spot and gripper; for a
        Picker the item and the strategy that failed), so it does not repeat them and tries
        something else, as the thesis's second priority does.  False = memoryless (the planner may repeat a failed grasp).

    Returns
    -------
    ClutterResults
        ``success_rate``, ``percent_cleared``, ``planning_s``, per-attempt ``records``.

    References
    ----------
    Breyer et al., CoRL 2020 (a round ends when the tote is empty, no grasp is found or two
    attempts fail in a row); thesis section 6.2.
    """
    from ..scene import make_scene, render

    if not isinstance(rounds, (int, np.integer)) or rounds < 1:
        raise InvalidParameterError(f"rounds must be a positive integer, got {rounds!r}")
    if not isinstance(n_items, (int, np.integer)) or n_items < 1:
        raise InvalidParameterError(f"n_items must be a positive integer, got {n_items!r}")
    policy = _as_policy(planner_or_picker)
    name = _policy_name(policy)
    seed = _seed_of(rng)
    cap = int(max_attempts) if max_attempts is not None else 2 * int(n_items) + 2
    res = ClutterResults(policy=name, n_items=int(n_items), rounds=int(rounds), seed=seed)
    t_start = time.perf_counter()
    for k in range(int(rounds)):
        scene_rng, g = _run_rngs(seed, k, name)
        scene = make_scene(draw_items(int(n_items), scene_rng, pool), rng=scene_rng, clutter=True)
        removed, fails, end = 0, 0, "attempt limit"
        exclude: list[Any] = []
        for a in range(cap):
            if not scene.items:
                end = "empty"
                break
            frame = render(scene, camera, rng=g)
            try:
                grasps, info = policy.plan(frame, scene, g, exclude=exclude)
            except (ModelFileError, UnknownMethodError) as exc:
                res.skipped = str(exc)
                res.wall_s = time.perf_counter() - t_start
                return res
            if not len(grasps):
                res.records.append(PickRecord(k, a, len(scene.items), False, "grasp not found",
                                              str(grasps.reason), "", "", "", info["planner_s"]))
                end = "no grasp"
                break
            t0 = time.perf_counter()
            ok, idx, reason, detail, gripper = execute_pick(scene, frame, grasps, rng=g, imprecision=imprecision,
                                                            params=outcome_params)
            src = grasps.meta.get("source")
            res.records.append(PickRecord(k, a, len(scene.items), ok, reason, detail,
                                          scene.items[idx].name if idx is not None else "", gripper,
                                          str(src[0]) if src is not None else grasps.method, info["planner_s"],
                                          time.perf_counter() - t0))
            if ok:
                scene = scene.remove(idx)
                removed += 1
                fails = 0
                _forget_last(exclude)
            else:
                fails += 1
                if memory:
                    _forget_last(exclude)
                    exclude.append(_memory(grasps, info, gripper))
                    exclude = exclude[-10:]
                if fails >= 2:
                    end = "two failures"
                    break
        else:
            if not scene.items:
                end = "empty"
        if not scene.items:
            end = "empty"
        res.cleared.append(removed)
        res.round_end.append(end)
        log.info("%s round %d: %d/%d cleared (%s)", name, k, removed, n_items, end)
    res.wall_s = time.perf_counter() - t_start
    return res


# -- the stow task ----------------------------------------------------------------------------
@dataclass
class StowRun:
    """One 15-minute stow run."""

    run: int
    stowed: int
    attempts: int
    robot_time_s: float
    planning_s: float
    end: str
    records: list[PickRecord] = field(default_factory=list)


@dataclass
class StowResults:
    """Results of :func:`stow_task` for one policy."""

    policy: str
    n_items: int
    time_budget_s: float
    motion: MotionModel
    seed: int
    runs: list[StowRun] = field(default_factory=list)
    wall_s: float = 0.0
    skipped: str = ""

    @property
    def mean_stowed(self) -> float:
        return float(np.mean([r.stowed for r in self.runs])) if self.runs else float("nan")

    @property
    def success_rate(self) -> float:
        recs = [x for r in self.runs for x in r.records]
        return 100.0 * sum(x.success for x in recs) / max(len(recs), 1)

    @property
    def planning_s(self) -> float:
        recs = [x for r in self.runs for x in r.records]
        return float(np.mean([x.planner_s for x in recs])) if recs else float("nan")

    def summary(self) -> dict[str, Any]:
        return {"policy": self.policy, "n_items": self.n_items, "time_budget_s": self.time_budget_s,
                "motion": asdict(self.motion), "seed": self.seed, "runs": len(self.runs),
                "stowed": [r.stowed for r in self.runs],
                "mean_stowed": None if not self.runs else round(self.mean_stowed, 2),
                "attempts": [r.attempts for r in self.runs],
                "success_rate": round(self.success_rate, 1),
                "planning_s": None if not self.runs else round(self.planning_s, 3),
                "end": [r.end for r in self.runs], "wall_s": round(self.wall_s, 1), "skipped": self.skipped}

    def to_dict(self) -> dict[str, Any]:
        return {**self.summary(), "records": [[x.to_dict() for x in r.records] for r in self.runs]}

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    def to_markdown(self) -> str:
        return stow_markdown([self])


def stow_markdown(results: Sequence[StowResults]) -> str:
    """One markdown table row per policy: items stowed of n in the time budget."""
    lines = ["| Policy | Runs | Items stowed (mean, per run) | Attempts per run | Pick success % "
             "| Planning s / attempt | Run ends |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        if r.skipped:
            lines.append(f"| {r.policy} | - | - | - | - | - | skipped: {r.skipped} |")
            continue
        s = r.summary()
        ends = ", ".join(f"{e} {s['end'].count(e)}" for e in sorted(set(s["end"])))
        lines.append(f"| {r.policy} | {len(r.runs)} | {r.mean_stowed:.1f} / {r.n_items} "
                     f"({', '.join(map(str, s['stowed']))}) | {np.mean(s['attempts']):.1f} | {r.success_rate:.1f} "
                     f"| {r.planning_s:.2f} | {ends} |")
    return "\n".join(lines) + "\n"


def stow_task(
    policy: Any,
    *,
    n_items: int = 20,
    time_budget_s: float = 900.0,
    motion: MotionModel | None = None,
    runs: int = 1,
    rng: None | int | np.random.Generator = None,
    imprecision: Any = None,
    outcome_params: Any = None,
    pool: str | Sequence[str] = "graspable",
    give_up_after: int = 3,
    camera: Any = None,
) -> StowResults:
    """The ARC'17 stow task in simulation: items stowed from a jumbled tote in a time budget.

    Each attempt renders the tote, plans (its measured time is charged), executes the best grasp
    (``motion.success_s`` or ``motion.failure_s`` is charged) and removes a lifted item.  After a
    failure the robot avoids what failed: a cloud policy drops grasps within 3 cm of the failed
    spot with the same gripper, a Picker policy the strategy that failed on that item (the next
    priority, or the next most visible item).  A run ends when the time is up (an
    attempt whose planning would end after the budget does not count), the tote is empty, or the
    policy finds no grasp ``give_up_after`` times in a row.

    Parameters
    ----------
    policy : str, CloudPolicy, PickerPolicy, Picker or Policy
        As in :func:`clear_tote`.
    n_items : int
        Items in the tote (ARC'17: 20).
    time_budget_s : float
        Robot time (ARC'17: 15 minutes = 900 s).
    motion : MotionModel, optional
        Motion time per attempt (default 20 s per pick-and-place, 12 s per failed attempt).
    runs : int
        Independent totes.
    rng : None, int or Generator
        Seed; run ``k``'s tote depends only on (seed, k).
    imprecision, outcome_params, pool, camera
        As in :func:`clear_tote`.
    give_up_after : int
        Consecutive "no grasp" results after which the run stops.

    Returns
    -------
    StowResults

    References
    ----------
    Thesis section 1.1.3 (20 items in an unstructured jumble, 15 minutes), Table 4.7.
    """
    from ..scene import make_scene, render

    if not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InvalidParameterError(f"runs must be a positive integer, got {runs!r}")
    if not np.isfinite(time_budget_s) or time_budget_s <= 0:
        raise InvalidParameterError(f"time_budget_s must be > 0 s, got {time_budget_s!r}")
    motion = motion or MotionModel()
    pol = _as_policy(policy)
    name = _policy_name(pol)
    seed = _seed_of(rng)
    res = StowResults(policy=name, n_items=int(n_items), time_budget_s=float(time_budget_s), motion=motion, seed=seed)
    t_start = time.perf_counter()
    for k in range(int(runs)):
        scene_rng, g = _run_rngs(seed, 1000 + k, name)
        scene = make_scene(draw_items(int(n_items), scene_rng, pool), rng=scene_rng, clutter=True)
        clock, stowed, none_row, a = 0.0, 0, 0, 0
        exclude: list[Any] = []
        run = StowRun(run=k, stowed=0, attempts=0, robot_time_s=0.0, planning_s=0.0, end="time up")
        while True:
            if not scene.items:
                run.end = "empty"
                break
            frame = render(scene, camera, rng=g)
            try:
                grasps, info = pol.plan(frame, scene, g, exclude=exclude)
            except (ModelFileError, UnknownMethodError) as exc:
                res.skipped = str(exc)
                res.wall_s = time.perf_counter() - t_start
                return res
            clock += motion.perception_s + info["planner_s"]
            run.planning_s += info["planner_s"]
            if clock > time_budget_s:
                clock = time_budget_s
                break
            if not len(grasps):
                none_row += 1
                exclude = []
                if none_row >= give_up_after:
                    run.end = "no grasp"
                    break
                continue
            none_row = 0
            ok, idx, reason, detail, gripper = execute_pick(scene, frame, grasps, rng=g, imprecision=imprecision,
                                                            params=outcome_params)
            cost = motion.success_s if ok else motion.failure_s
            if clock + cost > time_budget_s:  # the motion would not finish in time: not counted
                clock = time_budget_s
                break
            clock += cost
            src = grasps.meta.get("source")
            run.records.append(PickRecord(k, a, len(scene.items), ok, reason, detail,
                                          scene.items[idx].name if idx is not None else "", gripper,
                                          str(src[0]) if src is not None else grasps.method, info["planner_s"]))
            a += 1
            if ok:
                scene = scene.remove(idx)
                stowed += 1
                _forget_last(exclude)
            else:
                _forget_last(exclude)
                exclude.append(_memory(grasps, info, gripper))
                exclude = exclude[-10:]
        run.stowed, run.attempts, run.robot_time_s = stowed, len(run.records), clock
        res.runs.append(run)
        log.info("%s stow run %d: %d/%d stowed in %.0f s (%s)", name, k, stowed, n_items, clock, run.end)
    res.wall_s = time.perf_counter() - t_start
    return res


#: Clutter-mode weights right after a failed attempt: the planner's confidence over the height in
#: the pile.  Measured on the combined CNA picker, 10 x 5-item totes: 62 -> 70 % cleared with
#: seed 0, 74 -> 88 % with seed 1 (docs/experiments.md).
CAUTIOUS = {"weight_score": 0.9, "weight_height": 0.1}


def default_policies(*, include_agile: bool = True, include_selector: bool = True) -> list[Any]:
    """The compared policies: the thesis's scheme, the learned selector, each planner alone, clutter mode.

    * ``thesis: picker+table4.7`` - Picker with Table 4.7 on the most visible item's segment;
    * ``learned selector`` - the same Picker with ``item=None`` and the trained selector (only if
      ``graspkit/data/selector.npz`` loads);
    * ``clutter[cna]:vacuum``, ``clutter[cna]:pincher`` - CNA per surface, one gripper;
    * ``haf:pincher`` / ``agile:pincher`` - HAF / AGILE on the whole cloud (AGILE is reported as
      skipped when its model is missing);
    * ``clutter[cna]:vacuum+pincher`` and ``clutter[cna+haf]:vacuum+pincher`` - the combined clutter
      picker, the gripper chosen per grasp by the clutter score.

    The cloud policies use :data:`CAUTIOUS` right after a failed attempt.
    """
    from .picker import Picker

    out: list[Any] = [PickerPolicy(Picker(rng=0), name="thesis: picker+table4.7")]
    if include_selector:
        try:
            from .selector import LearnedSelector

            out.append(PickerPolicy(Picker(selector=LearnedSelector.load(), rng=0), use_names=False,
                                    name="learned selector"))
        except (ModelFileError, GraspkitError, OSError) as exc:
            log.info("learned selector not available: %s", exc)
            out.append(_Unavailable("learned selector", f"no trained selector ({exc})"))
    safe = dict(CAUTIOUS)
    out += [
        CloudPolicy("clutter", "vacuum", {"planners": ("cna",)}, cautious=safe),
        CloudPolicy("clutter", "pincher", {"planners": ("cna",)}, cautious=safe),
        CloudPolicy("clutter", "pincher", {"planners": ("haf",)}, name="haf:pincher", cautious=safe),
    ]
    if include_agile:
        out.append(CloudPolicy("clutter", "pincher", {"planners": ("agile",)}, name="agile:pincher", cautious=safe))
    out.append(CloudPolicy("clutter", "vacuum", {"planners": ("cna",), "grippers": ("vacuum", "pincher")},
                           cautious=safe))
    out.append(CloudPolicy("clutter", "vacuum", {"planners": ("cna", "haf"), "grippers": ("vacuum", "pincher")},
                           cautious=safe))
    return out


# -- the experiments the runner includes ------------------------------------------------------
@dataclass
class ClutterStowReport:
    """Clutter-removal and stow-task results of several policies, with the settings used."""

    clutter: list[ClutterResults]
    stow: list[StowResults]
    settings: dict[str, Any]
    wall_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"settings": self.settings, "wall_s": round(self.wall_s, 1),
                "clutter": [r.to_dict() for r in self.clutter], "stow": [r.to_dict() for r in self.stow]}

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    def to_markdown(self) -> str:
        s = self.settings
        parts = [
            f"### Tote emptying (VGN clutter-removal protocol)\n\n{s['clutter_rounds']} rounds x "
            f"{s['clutter_items']} items per policy, seed {s['seed']}, 1 cm / 1 deg robot imprecision, "
            f"failure memory {'on' if s['memory'] else 'off'}.\n\n" + clutter_markdown(self.clutter),
            f"### Stow task (ARC'17)\n\n{s['stow_runs']} run(s) x {s['stow_items']} items, "
            f"{s['time_budget_s']:.0f} s of robot time, motion {s['motion']['success_s']:.0f} s per pick-and-place "
            f"and {s['motion']['failure_s']:.0f} s per failed attempt plus the measured planning time, "
            f"seed {s['seed']}.\n\n" + stow_markdown(self.stow),
            f"Wall time: {self.wall_s:.0f} s.\n",
        ]
        return "\n".join(parts)


def run_clutter_stow(
    *,
    quick: bool = False,
    seed: int = 0,
    policies: Sequence[Any] | None = None,
    clutter_items: int | None = None,
    clutter_rounds: int | None = None,
    stow_items: int | None = None,
    stow_runs: int | None = None,
    time_budget_s: float = 900.0,
    motion: MotionModel | None = None,
    memory: bool = True,
    progress: Any = None,
) -> ClutterStowReport:
    """Both experiments for every policy of :func:`default_policies` (or ``policies``).

    Parameters
    ----------
    quick : bool
        CI mode: 3 items x 1 round of tote emptying, one stow run of 4 items in 120 s.
    seed : int
        Same seed, same totes for every policy.
    policies : list, optional
        Default :func:`default_policies`.
    clutter_items, clutter_rounds, stow_items, stow_runs : int, optional
        Defaults 5 x 10 and 20 x 2 (quick: 3 x 1 and 4 x 1).
    time_budget_s : float
        Stow-task robot time (900 s; quick: 120 s).
    motion : MotionModel, optional
    memory : bool
        As in :func:`clear_tote`.
    progress : callable, optional
        ``progress(message)`` after each policy (e.g. a progress bar's update).

    Returns
    -------
    ClutterStowReport
    """
    t0 = time.perf_counter()
    pols = list(policies) if policies is not None else default_policies()
    ci = clutter_items or (3 if quick else 5)
    cr = clutter_rounds or (1 if quick else 10)
    si = stow_items or (4 if quick else 20)
    sr = stow_runs or (1 if quick else 2)
    budget = 120.0 if quick and time_budget_s == 900.0 else float(time_budget_s)
    motion = motion or MotionModel()
    clutter, stow = [], []
    for p in pols:
        clutter.append(clear_tote(p, ci, rounds=cr, rng=seed, memory=memory))
        if progress is not None:
            progress(f"clutter {_policy_name(p)}")
    for p in pols:
        stow.append(stow_task(p, n_items=si, time_budget_s=budget, motion=motion, runs=sr, rng=seed))
        if progress is not None:
            progress(f"stow {_policy_name(p)}")
    settings = {"seed": int(seed), "quick": bool(quick), "clutter_items": ci, "clutter_rounds": cr,
                "stow_items": si, "stow_runs": sr, "time_budget_s": budget, "motion": asdict(motion),
                "memory": bool(memory), "pool": "graspable", "imprecision": {"position_error_m": 0.01,
                                                                              "angle_error_deg": 1.0}}
    return ClutterStowReport(clutter, stow, settings, time.perf_counter() - t0)
