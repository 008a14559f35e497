"""The Picker: strategies in order, fallbacks, the robot filter, and its trace."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.grasp import Grasps
from graspkit.strategy import picker as picker_module
from graspkit.strategy.picker import Picker
from graspkit.strategy.table import DEFAULT_STRATEGIES, Strategy, StrategyTable

CLOUD = np.random.default_rng(0).uniform(-0.02, 0.02, (200, 3))


def _grasps(n: int, method: str, gripper: str) -> Grasps:
    poses = np.repeat(np.eye(4)[None], n, axis=0)
    poses[:, 2, 3] = np.arange(n) * 0.01
    return Grasps(poses, np.linspace(1.0, 0.5, n) if n else np.zeros(0), method=method, gripper=gripper)


@pytest.fixture
def planned(monkeypatch):
    """Replace the planners: ``results[(planner, gripper)]`` grasps each, and record every call."""
    calls: list[tuple[str, str, dict]] = []
    results: dict[tuple[str, str], int] = {}

    def fake_plan(cloud, *, method, gripper, rng, up, **params):
        calls.append((method, gripper, params))
        n = results.get((method, gripper), 0)
        return _grasps(n, method, gripper) if n else Grasps.empty(f"{method} found nothing", method=method,
                                                                   gripper=gripper)

    monkeypatch.setattr(picker_module, "plan_grasps", fake_plan)
    return calls, results


def test_unnamed_item_without_selector_tries_the_default_order_until_one_works(planned):
    calls, results = planned
    results[("haf", "pincher")] = 3
    plan = Picker(rng=0).plan(CLOUD)
    assert [(c[0], c[1]) for c in calls] == [(s.planner, s.gripper) for s in DEFAULT_STRATEGIES]
    assert calls[0][2] == {"shape": "plane"}  # a strategy's params reach its planner
    assert plan.ok and plan.strategy == DEFAULT_STRATEGIES[2] and len(plan.grasps) == 3
    assert [t.n_grasps for t in plan.trace] == [0, 0, 3]
    assert plan.trace[0].reason == "cna found nothing" and plan.trace[2].reason is None


def test_first_working_strategy_stops_the_search(planned):
    calls, results = planned
    results[("cna", "vacuum")] = 2
    results[("haf", "pincher")] = 5
    plan = Picker(rng=0).plan(CLOUD)
    # the two first-priority strategies are compared (no p_success here: the thesis's order stays)
    assert [(c[0], c[1]) for c in calls] == [("cna", "vacuum"), ("cna", "pincher")]
    assert plan.grasps.gripper == "vacuum" and len(plan.trace) == 1
    assert plan.fallback == list(DEFAULT_STRATEGIES[1:])  # try twice: the next strategy stays in the plan


def test_a_named_item_uses_its_table_row_and_a_selector_is_ignored(planned):
    calls, results = planned
    table = StrategyTable.default()
    item = next(name for name in ("duct_tape", "crayons", "composition_book") if table.strategies(name))
    rows = table.strategies(item)
    results[(rows[0].planner, rows[0].gripper)] = 1

    class Never:
        def rank(self, points):
            raise AssertionError("the selector must not be asked about a named item")

    plan = Picker(table, selector=Never(), rng=0).plan(CLOUD, item=item)
    assert plan.strategy == rows[0] and calls[0][:2] == (rows[0].planner, rows[0].gripper)


def test_selector_order_is_followed_for_an_unnamed_item(planned):
    calls, results = planned
    order = [Strategy("agile", "pincher", 1), Strategy("cna", "vacuum", 2)]

    class Fixed:
        def rank(self, points):
            assert len(points) == len(CLOUD)
            return order

    results[("cna", "vacuum")] = 1
    plan = Picker(selector=Fixed(), rng=0).plan(CLOUD)
    assert [c[:2] for c in calls] == [("agile", "pincher"), ("cna", "vacuum")] and plan.strategy == order[1]


def test_unreachable_grasps_fall_back_to_the_next_strategy_and_say_why(planned):
    calls, results = planned
    results[("cna", "vacuum")] = 3
    results[("cna", "pincher")] = 2

    def reach(grasps, strategy):
        none = grasps.filter(np.zeros(len(grasps), bool))
        if strategy.gripper == "vacuum":  # reject all, with reasons
            rejected = Grasps(grasps.poses, grasps.scores, method=grasps.method, gripper=grasps.gripper,
                              meta={"reject_reason": np.array(["wrist limit", "IK failed", "wrist limit"][:len(grasps)])})
            return none, rejected
        return grasps, none

    plan = Picker(reachability=reach, rng=0).plan(CLOUD)
    assert plan.strategy == DEFAULT_STRATEGIES[1]
    assert plan.trace[0].n_grasps == 3 and plan.trace[0].n_reachable == 0 and len(plan.grasps) == 2
    assert plan.trace[0].reason == "grasp not reachable (wrist limit)"


def test_every_strategy_failing_gives_an_empty_plan_with_all_reasons(planned):
    plan = Picker(rng=0).plan(CLOUD)
    assert not plan.ok and plan.strategy is None and len(plan.trace) == len(DEFAULT_STRATEGIES)
    assert plan.reason.startswith("every strategy failed") and plan.reason.count("found nothing") == 3
    assert len(plan.summary().splitlines()) == 3


def test_an_item_with_no_strategy_is_an_empty_plan_without_planning(planned):
    calls, _ = planned
    table = StrategyTable.default()
    item = next(n for n in table.items if not table.strategies(n))  # thesis Table 4.6 items
    plan = Picker(table, rng=0).plan(CLOUD, item=item)
    assert not plan.ok and calls == [] and f"no strategy for item {item!r}" in plan.reason


def test_unnamed_item_goes_to_the_gripper_with_the_better_p_success(planned, monkeypatch):
    calls, results = planned
    results[("cna", "vacuum")] = 2
    results[("cna", "pincher")] = 2
    chance = {"vacuum": 0.5, "pincher": 0.8}
    inner = picker_module.plan_grasps

    def with_p(cloud, *, method, gripper, rng, up, **params):
        g = inner(cloud, method=method, gripper=gripper, rng=rng, up=up, **params)
        return g.with_meta(p_success=np.full(len(g), chance[gripper])) if len(g) else g

    monkeypatch.setattr(picker_module, "plan_grasps", with_p)
    plan = Picker(rng=0).plan(CLOUD)
    assert plan.strategy.gripper == "pincher" and plan.fallback[0].gripper == "vacuum"
    assert [t.strategy.gripper for t in plan.trace] == ["pincher"] and len(calls) == 2


def test_picker_passes_obstacles_and_imprecision_to_the_planners(planned):
    calls, results = planned
    results[("cna", "vacuum")] = 1
    wall = np.zeros((5, 3))
    Picker(rng=0).plan(CLOUD, obstacles=wall, imprecision=(0.02, 3.0))
    assert all(c[2]["obstacles"] is wall and c[2]["imprecision"] == (0.02, 3.0) for c in calls)
    with pytest.raises(Exception, match="imprecision"):
        Picker(rng=0).plan(CLOUD, imprecision=(-1.0, 2.0))


def test_an_unnamed_whole_tote_frame_is_planned_in_clutter_mode_with_one_gripper_per_strategy():
    from graspkit.scene import make_scene, render
    from graspkit.strategy.picker import Picker, looks_like_scene

    scene = make_scene(["expo_eraser", "windex", "duct_tape"], rng=4)
    frame = render(scene, rng=5)
    pts = frame.cloud.points[np.isfinite(frame.cloud.points).all(axis=1)]
    assert looks_like_scene(pts)
    plan = Picker(rng=0).plan(pts)
    assert plan.ok and plan.strategy.planner == "clutter"
    tags = np.asarray(plan.grasps.meta["gripper"]).astype(str)
    assert (tags == plan.strategy.gripper).all() and plan.grasps.gripper == plan.strategy.gripper
    assert [s.gripper for s in plan.fallback] == [g for g in ("vacuum", "pincher") if g != plan.strategy.gripper]
    # the best grasp is on an item, not on the tote floor or a wall
    labels = frame.cloud.fields["label"].reshape(-1)[np.isfinite(frame.cloud.points).all(axis=1)]
    items = pts[labels > 0]
    assert np.min(np.linalg.norm(items - plan.grasps.positions[0], axis=1)) < 0.02
    # the same frame with the whole-frame check off is one segment to CNA
    assert Picker(rng=0, scene_extent=None).plan(pts).strategy.planner == "cna"


def test_looks_like_scene_takes_the_widest_item_as_one_segment():
    from graspkit.errors import InvalidParameterError
    from graspkit.strategy.picker import Picker, looks_like_scene

    gen = np.random.default_rng(0)
    cloth = np.column_stack([gen.uniform(0, 0.398, 4000), gen.uniform(0, 0.187, 4000), np.full(4000, 0.02)])
    assert not looks_like_scene(cloth)  # the table cloth, 0.44 m across its diagonal
    stray = np.vstack([cloth, [[2.0, 2.0, 0.0]] * 5])  # a few leaked points far away do not count
    assert not looks_like_scene(stray)
    assert looks_like_scene(cloth * [1.5, 1.5, 1.0])
    assert looks_like_scene(cloth[:, [0, 2, 1]] * [1.5, 1.0, 1.5], up=(0.0, 1.0, 0.0))
    with pytest.raises(InvalidParameterError, match="scene_extent"):
        Picker(scene_extent=-1.0)
