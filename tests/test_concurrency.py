"""Thread safety: 4 threads x 50 mixed calls give, bitwise, the results of the same calls run serially.

The mix covers every planner through :func:`graspkit.plan_grasps` with both grippers,
:meth:`graspkit.strategy.picker.Picker.plan` and :func:`graspkit.robot.filter_reachable`.  The
shared caches (shipped models, feature sets, robot models) are emptied before the threads start,
so their lazy loads race too.
"""

from __future__ import annotations

import sys
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import graspkit
from graspkit import _threads
from graspkit.cloud.io import read_cloud
from graspkit.grasp import Grasps

N_THREADS = 4
CALLS_PER_THREAD = 50
UP = (0.0, -1.0, 0.0)  # the HAF sample cloud's camera frame


@pytest.fixture(scope="module")
def segment(real_data: Path) -> np.ndarray:
    pts = read_cloud(real_data / "clouds" / "haf" / "pcd1.pcd").finite().points
    return np.ascontiguousarray(pts[::6])  # 490 points: every planner finds grasps, quickly


def _array_bytes(v: Any) -> tuple[str, Any]:
    a = np.asarray(v)
    return str(a.dtype), (repr(a.tolist()) if a.dtype == object else a.tobytes())  # object: values, not pointers


def _fingerprint(obj: Any) -> Any:
    """Everything a result holds, as bytes, so equal fingerprints mean bitwise-equal results."""
    if isinstance(obj, Grasps):
        meta = tuple(sorted((k, _array_bytes(v)) for k, v in obj.meta.items()))
        return ("grasps", obj.poses.tobytes(), obj.scores.tobytes(), obj.widths.tobytes(), obj.method,
                obj.gripper, obj.reason, meta)
    if isinstance(obj, tuple):
        return tuple(_fingerprint(o) for o in obj)
    if hasattr(obj, "strategy") and hasattr(obj, "grasps"):  # a PickPlan
        label = obj.strategy.label if obj.strategy is not None else None
        return ("plan", label, _fingerprint(obj.grasps), tuple(t.n_grasps for t in obj.trace))
    raise TypeError(type(obj))


def _tasks(segment: np.ndarray) -> list[tuple[str, Callable[[], Any]]]:
    from graspkit.robot import filter_reachable, load_workcell
    from graspkit.strategy.picker import Picker
    from graspkit.transforms import pose_from_rt, rot_x, rot_z

    cloud = graspkit.Cloud(segment)
    small = segment[::2]  # AGILE's cost grows with the points: keep its share of the run small
    tote = load_workcell().tote2base[:3, 3] + [0.0, 0.0, 0.05]
    base = np.array([pose_from_rt(rot_z(np.radians(y)) @ rot_x(np.pi), tote + [0.04 * i - 0.1, 0.0, 0.0])
                     for i, y in enumerate([30.0, 240.0, 60.0, 90.0])])
    cam2base = pose_from_rt(rot_x(np.pi) @ rot_z(0.4), tote + [0.0, 0.0, 0.9])
    in_cam = Grasps(np.linalg.inv(cam2base) @ base, np.linspace(1, 0, len(base)), gripper="pincher")

    def plan(points: Any, method: str, gripper: str, seed: int) -> Callable[[], Any]:
        return lambda: graspkit.plan_grasps(points, method, gripper, rng=seed, up=UP)

    return [
        ("centroid/vacuum", plan(segment, "centroid", "vacuum", 0)),
        ("centroid/pincher", plan(cloud, "centroid", "pincher", 0)),
        ("cna/vacuum", plan(segment, "cna", "vacuum", 1)),
        ("cna/pincher", plan(cloud, "cna", "pincher", 2)),
        ("haf/pincher", plan(segment, "haf", "pincher", 3)),
        ("agile/pincher", plan(small, "agile", "pincher", 4)),
        ("clutter/vacuum", plan(segment, "clutter", "vacuum", 5)),
        ("clutter/pincher", plan(cloud, "clutter", "pincher", 6)),
        ("picker", lambda: Picker(up=UP, rng=7).plan(segment)),
        ("reach/left", lambda: filter_reachable(Grasps(base, gripper="pincher"), "left", rng=8)),
        ("reach/right", lambda: filter_reachable(Grasps(base, gripper="vacuum"), "right", rng=9)),
        ("reach/camera", lambda: filter_reachable(in_cam, "left", cloud2base=cam2base, rng=10)),
    ]


def _empty_shared_caches() -> None:
    from graspkit import agile, haf
    from graspkit.haf import features
    from graspkit.robot import baxter

    with _threads.LOAD_LOCK:
        haf._MODELS.clear()
        agile._MODELS.clear()
        features._DEFAULT.clear()
        baxter._load_arm_cached.cache_clear()


def test_threads_give_the_serial_results_bitwise(segment):
    tasks = _tasks(segment)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        serial = {name: _fingerprint(call()) for name, call in tasks}
        assert sum(len(v[1]) for v in serial.values() if v[0] == "grasps") > 0
        for name in ("cna/vacuum", "haf/pincher", "agile/pincher", "clutter/vacuum"):
            assert serial[name][1], f"{name} found no grasp: the comparison would be weak"
        rng = np.random.default_rng(0)
        # each thread runs every task at least once, then random ones, in its own order
        plans = [rng.permutation(list(range(len(tasks)))
                                 + rng.integers(0, len(tasks), CALLS_PER_THREAD - len(tasks)).tolist())
                 for _ in range(N_THREADS)]
        _empty_shared_caches()
        start = threading.Barrier(N_THREADS)

        def worker(order: np.ndarray) -> list[tuple[str, Any]]:
            start.wait()
            return [(tasks[i][0], _fingerprint(tasks[i][1]())) for i in order]

        interval = sys.getswitchinterval()
        sys.setswitchinterval(1e-5)  # switch threads every 10 us (default 5 ms): far more interleavings
        try:
            with ThreadPoolExecutor(N_THREADS) as pool:
                results = [r for f in [pool.submit(worker, o) for o in plans] for r in f.result()]
        finally:
            sys.setswitchinterval(interval)
    assert len(results) == N_THREADS * CALLS_PER_THREAD
    mismatched = sorted({name for name, fp in results if fp != serial[name]})
    assert not mismatched, f"results differ from the serial run for {mismatched}"


class _FakeController:
    """Records the BLAS limits applied and restored, like threadpoolctl's controller."""

    def __init__(self) -> None:
        self.active = 0
        self.applied = 0
        self.lock = threading.Lock()

    def limit(self, *, limits: int, user_api: str) -> Any:
        ctrl = self

        class Limiter:
            def __init__(self) -> None:
                with ctrl.lock:
                    ctrl.active += 1
                    ctrl.applied += 1

            def restore_original_limits(self) -> None:
                with ctrl.lock:
                    ctrl.active -= 1

        return Limiter()


def test_blas_limit_is_applied_once_and_restored_by_the_last_thread(monkeypatch):
    fake = _FakeController()
    monkeypatch.setitem(_threads._state, "controller", fake)
    monkeypatch.setitem(_threads._state, "looked_up", True)
    inside = threading.Barrier(N_THREADS)
    seen: list[int] = []

    def work() -> None:
        with _threads.blas_limit(1):
            inside.wait()  # all threads are inside the limit at once
            with _threads.blas_limit(2):  # nested: joins the active limit
                seen.append(fake.active)
            inside.wait()

    threads = [threading.Thread(target=work) for _ in range(N_THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert seen == [1] * N_THREADS  # one process-wide limit while the threads overlap
    assert fake.applied == 1 and fake.active == 0  # applied once, restored once, at the end
    with _threads.blas_limit(None):
        assert fake.active == 0
    assert _threads._state["depth"] == 0
