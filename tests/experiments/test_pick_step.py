"""The simulated pick step: which item a grasp touches, item draws, random streams, memory."""

from __future__ import annotations

import numpy as np

from graspkit.scene import make_scene, render
from graspkit.experiments.pick_step import draw_items, touched_item


def test_touched_item_finds_the_item_under_a_top_down_pose() -> None:
    scene = make_scene(["expo_eraser", "composition_book", "crayons"], rng=1, clutter=True)
    frame = render(scene, rng=1)
    for j, it in enumerate(scene.items):
        top = it.mesh.bounds[1, 2]
        xy = it.mesh.bounds.mean(axis=0)[:2]
        # only test items whose centre column is not covered by another item
        pose = np.diag([1.0, -1.0, -1.0, 1.0])
        pose[:3, 3] = (xy[0], xy[1], top)
        got = touched_item(scene, frame, pose)
        covered = any(o.mesh.bounds[0, 2] > top - 1e-3 and np.all(np.abs(o.mesh.bounds.mean(0)[:2] - xy) < 0.05)
                      for k, o in enumerate(scene.items) if k != j)
        if not covered:
            assert got == j


def test_draw_items_excludes_table_4_6_items() -> None:
    names = draw_items(33, np.random.default_rng(0))
    assert len(set(names)) == 33
    assert "epsom_salts" not in names and "mesh_cup" not in names


def test_scene_streams_depend_on_seed_and_run_only_attempt_streams_on_the_policy_too() -> None:
    from graspkit.experiments.pick_step import run_rngs

    s1, a1 = run_rngs(3, 0, "policy a")
    s2, a2 = run_rngs(3, 0, "policy b")
    s3, _ = run_rngs(3, 1, "policy a")
    x1, x2, x3 = s1.random(4), s2.random(4), s3.random(4)
    assert np.array_equal(x1, x2) and not np.array_equal(x1, x3)  # every policy sees the same totes
    assert not np.array_equal(a1.random(4), a2.random(4))


def test_seed_of_turns_any_rng_into_a_reproducible_int() -> None:
    from graspkit.experiments.pick_step import seed_of

    assert seed_of(7) == 7
    g1, g2 = np.random.default_rng(1), np.random.default_rng(1)
    assert seed_of(g1) == seed_of(g2) and 0 <= seed_of(g1) < 2**31 - 1
    assert isinstance(seed_of(None), int)


def test_failure_memory_marks_the_last_attempt_until_forgotten() -> None:
    from graspkit.experiments.pick_step import failure_memory, forget_last
    from graspkit.grasp import Grasps

    poses = np.repeat(np.eye(4)[None], 2, axis=0)
    poses[:, :3, 3] = [[0.1, 0.2, 0.3], [0.0, 0.0, 0.0]]
    g = Grasps(poses, np.array([0.9, 0.1]), method="cna", gripper="vacuum")
    mem = failure_memory(g, {"item_hint": 4}, "vacuum")
    np.testing.assert_allclose(mem["position"], [0.1, 0.2, 0.3])
    assert mem["label"] == 4 and mem["strategy"] == "cna+vacuum" and mem["last"] is True
    assert failure_memory(g, {"strategy": "haf+pincher"}, "pincher")["strategy"] == "haf+pincher"
    exclude = [mem, "not a memory"]
    forget_last(exclude)
    assert mem["last"] is False and exclude[1] == "not a memory"
