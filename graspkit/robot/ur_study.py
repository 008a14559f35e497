"""The free-wrist arm on Baxter's study: the same top-down tote grasps, at every roll, on the UR5.

:func:`ur_reach_study` builds the grid of :func:`graspkit.robot.study.reach_study` in the tote
frame (the same positions over the tote floor, the same headings) and places it in the UR's own
work cell (:func:`graspkit.robot.arms.robot_workcell`), so each grasp is the same grasp relative to
the tote for both robots.  One condition, ``free_wrist``: the grasps as planned, no compensation
(the UR's wrist joints turn +-2 pi).  :func:`placement_sweep` is the measurement behind the UR
cell's tote distance.

References
----------
Thesis chapter 6 (a wrist that can take any rotation), section 5.3 (Figure 5.1).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..grasp import Grasps
from ..transforms import pose_from_rt
from .reach import ReachParams
from .study import StudyResult, _top_down_grid
from .workcell import Workcell

__all__ = ["UR_CONDITIONS", "ur_reach_study", "placement_sweep", "placement_table", "ur_ik_round_trip"]

#: The UR study's conditions.
UR_CONDITIONS = ("free_wrist",)


def _run(poses: np.ndarray, robot: str, gripper: str, c2b: np.ndarray | None, params: ReachParams | None,
         rng: int) -> tuple[np.ndarray, np.ndarray]:
    from .ur_reach import filter_reachable_ur

    g = Grasps(poses, np.linspace(1.0, 0.0, len(poses)), gripper=gripper, method="grid")
    kept, rejected = filter_reachable_ur(g, robot, cloud2base=c2b, params=params, rng=rng)
    ok = np.zeros(len(g), dtype=bool)
    ok[kept.meta["source_index"]] = True
    why = np.full(len(g), "", dtype=object)
    why[rejected.meta["source_index"]] = rejected.meta["reject_reason"]
    return ok, why.astype(str)


def ur_reach_study(
    robot: str = "ur5",
    *,
    workcell: Workcell | None = None,
    spacing: float = 0.05,
    height: float = 0.05,
    roll_step_deg: float = 15.0,
    params: ReachParams | None = None,
    rng: int = 0,
) -> StudyResult:
    """Run the reachability study on the free-wrist UR arm.

    Parameters
    ----------
    robot : str
        ``"ur5"``.
    workcell : Workcell, optional
        Default the bundled UR cell (``workcell_arc2017_ur5.json``).
    spacing, height, roll_step_deg : float
        As :func:`graspkit.robot.study.reach_study`: grid step (m), height above the tote floor
        (m), roll step (degrees).
    params : ReachParams, optional
        Default :func:`graspkit.robot.ur_reach.default_ur_params`.
    rng : int
        Seed of the IK's random restarts.

    Returns
    -------
    StudyResult
        ``arm`` is the robot name, ``gripper`` ``"wide"``, one condition ``"free_wrist"``.
    """
    from .arms import DEFAULT_GRIPPER, check_robot, robot_workcell

    robot = check_robot(robot)
    wc = workcell or robot_workcell(robot)
    pos = wc.tote_grid(spacing=spacing, height=height)
    local = (pos - wc.tote2base[:3, 3]) @ wc.tote2base[:3, :3]
    rolls = np.radians(np.arange(0.0, 360.0, roll_step_deg))
    gripper = DEFAULT_GRIPPER[robot]
    res = StudyResult(arm=robot, gripper=gripper, positions=pos, local=local, rolls=rolls,
                      tote_inner_size=wc.tote_inner_size)
    ok, why = _run(_top_down_grid(pos, rolls), robot, gripper, None, params, rng)
    shape = (len(pos), len(rolls))
    res.reachable["free_wrist"] = ok.reshape(shape)
    res.reasons["free_wrist"] = why.reshape(shape)
    res.closing_kept["free_wrist"] = np.ones(shape, dtype=bool)
    return res


def placement_sweep(
    robot: str = "ur5",
    *,
    distances: Sequence[float] = (0.45, 0.50, 0.55, 0.575, 0.60, 0.65, 0.70),
    drops: Sequence[float] = (0.0, 0.15),
    spacing: float = 0.05,
    height: float = 0.05,
    roll_step_deg: float = 45.0,
    rng: int = 0,
) -> list[dict]:
    """Fraction of top-down tote grasps the UR reaches for candidate tote placements.

    The tote stands straight in front of the base (its long side along the base x), its centre
    ``distance`` in front and its rim ``drop`` below the base plate.

    Parameters
    ----------
    robot : str
        ``"ur5"``.
    distances : sequence of float
        Base-to-tote-centre distances along x (m).
    drops : sequence of float
        Rim heights below the base plate (m, >= 0).
    spacing, height, roll_step_deg : float
        The grid, as :func:`ur_reach_study`.
    rng : int
        IK seed.

    Returns
    -------
    list of dict
        ``{"distance", "drop", "reachable", "near_half", "far_half", "reasons"}`` per placement.
    """
    from .arms import DEFAULT_GRIPPER, check_robot, robot_workcell

    robot = check_robot(robot)
    ref = robot_workcell(robot)
    depth = ref.tote_inner_size[2]
    rolls = np.radians(np.arange(0.0, 360.0, roll_step_deg))
    rows = []
    for d in distances:  # a handful of placements; each batch is one filter call
        for drop in drops:
            t2b = pose_from_rt(np.eye(3), np.array([float(d), 0.0, -depth - float(drop)]))
            wc = Workcell("sweep", t2b, ref.bin2base, ref.tote_inner_size, ref.bin_inner_size)
            pos = wc.tote_grid(spacing=spacing, height=height)
            ok, why = _run(_top_down_grid(pos, rolls), robot, DEFAULT_GRIPPER[robot], None, None, rng)
            ok = ok.reshape(len(pos), len(rolls))
            far = pos[:, 0] > d
            rows.append({"distance": float(d), "drop": float(drop), "reachable": float(ok.mean()),
                         "near_half": float(ok[~far].mean()), "far_half": float(ok[far].mean()),
                         "reasons": {k: int((why == k).sum()) for k in ("out_of_workspace", "no_ik",
                                                                          "self_collision")}})
    return rows


def placement_table(rows: list[dict]) -> str:
    """A Markdown table of :func:`placement_sweep`'s rows."""
    lines = ["| tote centre in front (m) | rim below base (m) | reachable | near half | far half | no IK | self-collision |",
             "|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['distance']:.3f} | {r['drop']:.2f} | {100 * r['reachable']:.1f} % | "
                     f"{100 * r['near_half']:.1f} % | {100 * r['far_half']:.1f} % | {r['reasons']['no_ik']} | "
                     f"{r['reasons']['self_collision']} |")
    return "\n".join(lines)


def ur_ik_round_trip(robot: str = "ur5", *, n: int = 600, rng: int = 0) -> dict:
    """IK of FK(q) for ``n`` random configurations inside the URDF limits (elbow 0.3 to 2.8 rad bent).

    Success is the IK's own test with a 0.5 degree rotation tolerance (position 1 mm).

    Returns
    -------
    dict
        ``{"n", "success", "median_ms", "max_pos_error_mm", "max_rot_error_deg"}`` over the successes.
    """
    import time

    from .ik import IKParams
    from .ur import load_ur, solve_ur_ik

    a = load_ur(robot)
    gen = np.random.default_rng(rng)
    params = IKParams(rot_tol=np.radians(0.5))
    times, pos_err, rot_err = [], [], []
    ok = 0
    a.nearest_seeds(np.eye(4), 1)  # build the seed library outside the timing
    for _ in range(n):  # one IK per configuration, as the filter runs them
        q = a.lower + (a.upper - a.lower) * gen.random(6)
        q[2] = gen.choice([-1.0, 1.0]) * gen.uniform(0.3, 2.8)
        target = a.fk(q)
        t0 = time.perf_counter()
        res = solve_ur_ik(target, a, params=params, rng=gen)
        times.append(time.perf_counter() - t0)
        if res.success:
            ok += 1
            T = a.fk(res.q)
            pos_err.append(np.linalg.norm(T[:3, 3] - target[:3, 3]))
            c = (np.trace(T[:3, :3].T @ target[:3, :3]) - 1) / 2
            rot_err.append(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    return {"n": n, "success": ok, "median_ms": float(1e3 * np.median(times)),
            "max_pos_error_mm": float(1e3 * max(pos_err, default=np.nan)),
            "max_rot_error_deg": float(max(rot_err, default=np.nan))}
