"""Pick policies of the tote-emptying and stow experiments.

A *policy* plans one pick from a rendered tote.  :class:`CloudPolicy` plans on the whole tote cloud
(``"clutter"``, ``"haf"``, ``"agile"``, or any registered method).  :class:`PickerPolicy` is the
thesis's pipeline: the vision pipeline hands over the segment of the most visible item (with
leakage), and a :class:`~graspkit.strategy.Picker` runs that item's strategies (Table 4.7 with the
item's name, or the learned selector without it).  :func:`default_policies` is the compared set.

References
----------
Thesis section 4.1.3 (the segment as the vision pipeline gives it), Table 4.7, section 6.2 (clutter).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, Sequence

import numpy as np

from ..errors import GraspkitError, ModelFileError, UnknownMethodError
from ..grasp import Grasps

__all__ = ["Policy", "CloudPolicy", "PickerPolicy", "CAUTIOUS", "default_policies", "clutter_policies", "gripper_of",
           "policy_name", "as_policy"]

log = logging.getLogger(__name__)


class Policy(Protocol):
    """Anything that plans one pick from a rendered tote."""

    name: str

    def plan(self, frame: Any, scene: Any, rng: np.random.Generator,
             exclude: Sequence[Any] = ()) -> tuple[Grasps, dict[str, Any]]: ...


def gripper_of(grasps: Grasps, i: int = 0) -> str:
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
    gripper : str, tuple of str or None
        Gripper for the method; a tuple plans for several (clutter mode, like ``params["grippers"]``);
        None = the method's default (clutter mode: vacuum and Pincher).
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
    gripper: Any = "vacuum"
    params: Mapping[str, Any] = field(default_factory=dict)
    name: str = ""
    taboo_radius: float = 0.06
    cautious: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.name:
            grippers = self.params.get("grippers")
            if isinstance(self.gripper, (tuple, list)):
                grippers = grippers or tuple(self.gripper)
            g = "+".join(grippers) if grippers else (self.gripper or "default")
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
            mine = np.array([gripper_of(grasps, i) for i in range(len(grasps))], dtype=object)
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
        from ..strategy.picker import Picker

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
    from ..strategy.picker import Picker

    out: list[Any] = [PickerPolicy(Picker(rng=0), name="thesis: picker+table4.7")]
    if include_selector:
        try:
            from ..strategy.selector import LearnedSelector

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


def clutter_policies(*, include_agile: bool = True) -> list[Any]:
    """The dense-clutter comparison: clutter mode on the whole frame, per gripper set and planner.

    * ``clutter:vacuum``, ``clutter:wide`` - every planner, one gripper;
    * ``clutter:vacuum+wide`` - both;
    * ``clutter:default`` - the defaults (vacuum and Pincher);
    * ``haf:wide`` - HAF alone with the wide gripper (its trained model), on the whole frame;
    * ``agile:pincher`` - AGILE alone (its trained two-finger model is the Pincher's).

    Each policy remembers its failed spots (``avoid``) and plays safe after a failure (:data:`CAUTIOUS`).
    """
    safe = dict(CAUTIOUS)
    out: list[Any] = [
        CloudPolicy("clutter", ("vacuum",), cautious=safe),
        CloudPolicy("clutter", ("wide",), cautious=safe),
        CloudPolicy("clutter", ("vacuum", "wide"), cautious=safe),
        CloudPolicy("clutter", None, name="clutter:default", cautious=safe),
        CloudPolicy("clutter", ("wide",), {"planners": ("haf",)}, name="haf:wide", cautious=safe),
    ]
    if include_agile:
        out.append(CloudPolicy("clutter", ("pincher",), {"planners": ("agile",)}, name="agile:pincher", cautious=safe))
    return out


def policy_name(policy: Any) -> str:
    return str(getattr(policy, "name", type(policy).__name__))


def as_policy(p: Any) -> Any:
    if isinstance(p, str):
        return CloudPolicy(p, gripper="vacuum" if p in ("clutter", "cna") else "pincher")
    if hasattr(p, "plan") and hasattr(p, "table"):  # a bare Picker
        return PickerPolicy(p, name="picker")
    return p
