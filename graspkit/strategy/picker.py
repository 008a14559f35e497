"""The :class:`Picker`: run an item's strategies in order, falling back on failure.

References
----------
Thesis section 4.1.4 (first and second priority, "blindly try picking it up more than once") and
section 5.2.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from ..cloud.types import PointsLike, as_cloud
from ..errors import GraspkitError, InvalidParameterError
from ..grasp import Grasps
from ..grippers import get_gripper
from .._validate import as_rng, check_up
from ..planners import plan_grasps
from .table import DEFAULT_STRATEGIES, Strategy, StrategyTable

__all__ = ["Picker", "PickPlan", "TraceEntry", "Selector", "ARM_FOR_GRIPPER", "SCENE_EXTENT", "looks_like_scene",
           "picker_unnamed"]

#: An unnamed input whose footprint (seen along ``up``, 1st to 99th percentile of the points) has a
#: diagonal longer than this (m) is a whole frame, not one item's segment: the Picker plans it in
#: clutter mode.  The widest ARC'17 item, the folded table cloth, spans 0.44 m; the tote 0.71 m.
SCENE_EXTENT = 0.5

#: The thesis's arms: the Pincher on the left, the vacuum on the right (section 3.2).
ARM_FOR_GRIPPER = {"pincher": "left", "vacuum": "right"}

# reachability(grasps, strategy) -> (kept, rejected)
Reachability = Callable[[Grasps, Strategy], tuple[Grasps, Grasps]]


class Selector(Protocol):
    """Anything that ranks strategies for an unnamed item from its cloud."""

    def rank(self, points: PointsLike) -> list[Strategy]: ...


@dataclass(frozen=True)
class TraceEntry:
    """What one strategy attempt produced."""

    strategy: Strategy
    n_grasps: int
    n_reachable: int
    reason: str | None
    time_s: float


@dataclass
class PickPlan:
    """Result of :meth:`Picker.plan`.

    Attributes
    ----------
    grasps : Grasps
        The grasps of the strategy that worked, best first; ``grasps.gripper`` names the gripper.
        Empty with a reason when every strategy failed.
    strategy : Strategy or None
        The strategy that produced ``grasps``.
    trace : list of TraceEntry
        Every strategy tried, in order.
    fallback : list of Strategy
        The strategies after the one that worked, in order: the thesis's "try picking it up more
        than once" (section 4.1.4) retries with the next one when the pick fails.
    softness : float or None
        For an unnamed item without a selector: how soft or porous the segment looks
        (:func:`graspkit.strategy.features.softness`), in [0, 1].
    """

    grasps: Grasps
    strategy: Strategy | None
    trace: list[TraceEntry] = field(default_factory=list)
    fallback: list[Strategy] = field(default_factory=list)
    softness: float | None = None

    @property
    def ok(self) -> bool:
        return len(self.grasps) > 0

    @property
    def reason(self) -> str | None:
        return self.grasps.reason

    def summary(self) -> str:
        lines = []
        for t in self.trace:
            status = f"{t.n_grasps} grasp(s), {t.n_reachable} reachable" if t.n_grasps else f"none ({t.reason})"
            lines.append(f"{t.strategy.label:<14} {status}  [{t.time_s * 1e3:.1f} ms]")
        return "\n".join(lines)


class Picker:
    """Plan a pick with the strategy table, a learned selector and an optional robot filter.

    Parameters
    ----------
    table : StrategyTable, optional
        Per-item strategies; the thesis's Table 4.7 by default.
    selector : Selector, optional
        Ranks strategies for ``item=None``.  Without one, the thesis's strategies (CNA+vacuum,
        CNA+Pincher, HAF+Pincher) are tried, the first two in the order of their best
        ``p_success``, the vacuum's discounted by how soft or porous the segment looks (see
        :meth:`plan`).
    reachability : callable, optional
        ``f(grasps, strategy) -> (kept, rejected)``; e.g. :meth:`Picker.baxter_reachability`.
        A strategy whose grasps are all rejected falls back to the next one.
    up : (3,) float
        Direction against gravity in the cloud frame.
    rng : None, int or Generator
        Seed for the planners.
    scene_extent : float or None
        An unnamed input wider than this (m, :func:`looks_like_scene`) is planned as a whole frame
        (clutter mode with the vacuum and the Pincher); None always plans it as one item's segment.
    """

    def __init__(
        self,
        table: StrategyTable | None = None,
        *,
        selector: Selector | None = None,
        reachability: Reachability | None = None,
        up: Sequence[float] = (0.0, 0.0, 1.0),
        rng: None | int | np.random.Generator = None,
        scene_extent: float | None = SCENE_EXTENT,
    ) -> None:
        if scene_extent is not None and (isinstance(scene_extent, bool) or not isinstance(scene_extent, (int, float))
                                         or not np.isfinite(scene_extent) or scene_extent <= 0):
            raise InvalidParameterError(f"scene_extent must be None or a length > 0 (m), got {scene_extent!r}")
        self.scene_extent = None if scene_extent is None else float(scene_extent)
        self.table = table if table is not None else StrategyTable.default()
        self.selector = selector
        self.reachability = reachability
        self.up = tuple(float(u) for u in up)
        self.rng = as_rng(rng)

    @staticmethod
    def baxter_reachability(cloud2base: np.ndarray, **kwargs: Any) -> Reachability:
        """A reachability filter on the thesis's Baxter (Pincher left, vacuum right), with roll compensation."""
        from .. import robot

        def check(grasps: Grasps, strategy: Strategy) -> tuple[Grasps, Grasps]:
            arm = ARM_FOR_GRIPPER.get(strategy.gripper, "left")
            compensated = robot.compensate_roll(grasps, arm=arm, cloud2base=cloud2base)
            return robot.filter_reachable(compensated, arm=arm, cloud2base=cloud2base, **kwargs)

        return check

    def strategies_for(self, points: PointsLike, item: str | None) -> list[Strategy]:
        """The ordered strategies to try for ``item`` (or, unnamed, as the selector ranks them)."""
        if item is not None:
            return self.table.strategies(item)
        if self.selector is not None:
            return list(self.selector.rank(points))
        return list(DEFAULT_STRATEGIES)

    def plan(self, points: PointsLike, item: str | None = None, *, obstacles: Any = None,
             imprecision: Any = (0.01, 2.0)) -> PickPlan:
        """Run the strategies in order until one gives a (reachable) grasp.

        With no item name and no selector, the two first-priority strategies (CNA with the
        vacuum, CNA with the Pincher) are both planned, and the one whose best grasp has the
        higher chance of success goes first.  Each chance carries what geometry cannot see of the
        material.  The default pinch is judged soft with the chance
        :func:`graspkit.robust.options.soft_chance` (the catalog's 0.25 share of deformable items,
        or more where the segment looks soft) and rigid otherwise; CNA does this itself.  The
        suction chance assumes a surface that seals, so it is multiplied by ``1 - softness``, the
        segment's softness score (:func:`graspkit.strategy.features.softness`, in [0, 1]: local
        roughness, the residual of the best plane, and the share of holes inside the footprint's
        hull), which rises on exactly what breaks a seal: wrinkles, mesh and holes.
        The two chances are then compared as they are.  The other strategies follow in the
        thesis's order.  A named item that the catalog passport marks deformable is planned with
        ``soft=True``.

        Parameters
        ----------
        points : Cloud or (N, 3) array
            The item's segment.
        item : str, optional
            Official ARC'17 name; ``None`` lets the selector choose.
        obstacles : (M, 3) float, optional
            The rest of the frame (tote walls and floor, neighbours), passed to every planner.
        imprecision : (float, float)
            RMS position (m) and rotation (deg) error of the arm, passed to every planner.
        """
        from ..robust.options import robust_options

        cloud = as_cloud(points)
        robust_options(obstacles, imprecision)  # bad values raise before any planning
        robust: dict[str, Any] = {}
        if obstacles is not None:
            robust["obstacles"] = obstacles
        if tuple(float(v) for v in imprecision) != (0.01, 2.0):
            robust["imprecision"] = imprecision
        if item is not None and _deformable(item):
            robust["soft"] = True
        if item is None and self.scene_extent is not None and looks_like_scene(cloud.points, self.up, self.scene_extent):
            return self._plan_scene(cloud, robust)
        strategies = self.strategies_for(cloud, item)
        if not strategies:
            why = self.table.no_grasp_reason(item) if item else None
            reason = f"no strategy for item {item!r}" + (f" ({why})" if why else "")
            return PickPlan(Grasps.empty(reason), None, [])
        done: dict[int, tuple[Grasps, float]] = {}
        soft_score = None
        if item is None and self.selector is None:
            strategies, done, soft_score = self._compare(cloud, strategies, robust)

        def planned(k: int, strategy: Strategy) -> tuple[Grasps, float]:
            if k in done:
                return done[k]
            t0 = time.perf_counter()
            grasps = self._run(cloud, strategy, robust)
            return grasps, time.perf_counter() - t0

        return self._first_reachable(strategies, planned, soft_score)

    def _first_reachable(self, strategies: list[Strategy], planned: Callable[[int, Strategy], tuple[Grasps, float]],
                         soft_score: float | None) -> PickPlan:
        """Try ``strategies`` in order (``planned(k, strategy) -> (grasps, seconds)``); the first with a
        reachable grasp makes the plan, the rest are its fallback."""
        trace: list[TraceEntry] = []
        for k, strategy in enumerate(strategies):
            grasps, dt = planned(k, strategy)
            t0 = time.perf_counter()
            reason = grasps.reason if not len(grasps) else None
            kept = grasps
            if len(grasps) and self.reachability is not None:
                kept, rejected = self.reachability(grasps, strategy)
                if not len(kept):
                    reasons = rejected.meta.get("reject_reason")
                    common = _most_common(reasons) if reasons is not None and len(reasons) else "unknown"
                    reason = f"grasp not reachable ({common})"
            trace.append(TraceEntry(strategy, len(grasps), len(kept), reason, dt + time.perf_counter() - t0))
            if len(kept):
                return PickPlan(kept, strategy, trace, list(strategies[k + 1:]), soft_score)
        last = "; ".join(f"{t.strategy.label}: {t.reason}" for t in trace)
        return PickPlan(Grasps.empty(f"every strategy failed ({last})"), None, trace, [], soft_score)

    def _plan_scene(self, cloud: Any, robust: dict[str, Any]) -> PickPlan:
        """A whole frame: clutter mode once with both grippers, then one strategy per gripper, in the
        order of each gripper's best grasp (the other stays the fallback)."""
        t0 = time.perf_counter()
        both = plan_grasps(cloud, method="clutter", gripper=SCENE_GRIPPERS, rng=self.rng, up=self.up, **robust)
        dt = time.perf_counter() - t0
        if not len(both):
            first = Strategy("clutter", SCENE_GRIPPERS[0], 1, {"grippers": (SCENE_GRIPPERS[0],)})
            return PickPlan(both, None, [TraceEntry(first, 0, 0, both.reason, dt)])
        tags = np.array([str(t) for t in both.meta.get("gripper", np.full(len(both), both.gripper))])
        order = list(dict.fromkeys(tags.tolist()))  # grippers by their best grasp
        order += [g for g in SCENE_GRIPPERS if g not in order]
        strategies = [Strategy("clutter", g, 1, {"grippers": (g,)}) for g in order]

        def planned(k: int, strategy: Strategy) -> tuple[Grasps, float]:
            part = both.filter(tags == strategy.gripper)
            part.gripper = strategy.gripper
            if not len(part):
                part = Grasps.empty(f"no {strategy.gripper} grasp in the frame", method="clutter",
                                    gripper=strategy.gripper)
            return part, dt if k == 0 else 0.0  # one clutter-mode call served every strategy

        return self._first_reachable(strategies, planned, None)

    def _run(self, cloud: Any, strategy: Strategy, robust: dict[str, Any]) -> Grasps:
        return plan_grasps(cloud, method=strategy.planner, gripper=strategy.gripper, rng=self.rng, up=self.up,
                           **robust, **dict(strategy.params))

    def _compare(self, cloud: Any, strategies: list[Strategy], robust: dict[str, Any]
                 ) -> tuple[list[Strategy], dict[int, tuple[Grasps, float]], float | None]:
        """Order the first strategy of each gripper by best ``p_success`` (the suction's by ``1 - softness``)."""
        from .features import softness

        firsts: dict[str, int] = {}
        for k, s in enumerate(strategies):
            firsts.setdefault(get_gripper(s.gripper).kind, k)
        if len(firsts) < 2:
            return strategies, {}, None
        done: dict[int, tuple[Grasps, float]] = {}
        best: dict[int, float] = {}
        for k in sorted(firsts.values()):  # two planner calls, one per gripper
            t0 = time.perf_counter()
            g = self._run(cloud, strategies[k], robust)
            done[k] = (g, time.perf_counter() - t0)
            p = g.meta.get("p_success")
            best[k] = float(np.max(p)) if p is not None and len(p) else 0.0
        try:
            soft = softness(cloud.points, up=self.up)[0] if len(cloud.points) >= 10 else 0.0
        except GraspkitError:
            soft = 0.0
        value = {k: best[k] * (1.0 - soft) if get_gripper(strategies[k].gripper).is_suction else best[k] for k in best}
        first = max(sorted(value), key=lambda k: value[k])  # ties keep the thesis's order
        order = [first] + [k for k in range(len(strategies)) if k != first]
        return [strategies[k] for k in order], {order.index(k): v for k, v in done.items()}, soft


#: The grippers of a whole frame's clutter-mode plan (the thesis's pair).
SCENE_GRIPPERS = ("vacuum", "pincher")


def looks_like_scene(points: Any, up: Any = (0.0, 0.0, 1.0), extent: float = SCENE_EXTENT) -> bool:
    """True when the points' footprint seen along ``up`` is wider than any one item.

    The diagonal of the box between the 1st and the 99th percentile of the points on two axes
    perpendicular to ``up`` (a few stray or leaked points do not count) is compared with
    ``extent`` (m).
    """
    from ..transforms import orthonormal_axis

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 10:
        return False
    u = check_up(up)
    e1 = orthonormal_axis(u)
    uv = np.column_stack([pts @ e1, pts @ np.cross(u, e1)])
    lo, hi = np.percentile(uv, [1.0, 99.0], axis=0)
    return bool(np.hypot(*(hi - lo)) > extent)


def _deformable(item: str) -> bool:
    """True when the catalog passport of ``item`` says it is deformable (False for unknown names)."""
    from ..scene.catalog import get_item

    try:
        return bool(get_item(item).deformable)
    except GraspkitError:
        return False


def _most_common(values: np.ndarray) -> str:
    vals, counts = np.unique(np.asarray(values).astype(str), return_counts=True)
    return str(vals[np.argmax(counts)])


def picker_unnamed(points: PointsLike, *, gripper: Any = None, up: Sequence[float] = (0.0, 0.0, 1.0),
                   rng: None | int | np.random.Generator = None, obstacles: Any = None, **picker_kw: Any) -> Grasps:
    """The Picker on an item it is not told the name of, as a planner function.

    ``Picker(up=up, rng=rng, **picker_kw).plan(points, obstacles=obstacles).grasps``, with the
    signature the simulated trials call planners with
    (:func:`graspkit.evaluate.isolated_trials`).  ``gripper`` is ignored: the Picker chooses it,
    and the returned grasps name it (``grasps.gripper``), which is the gripper they are judged with.
    """
    return Picker(up=up, rng=rng, **picker_kw).plan(points, obstacles=obstacles).grasps
