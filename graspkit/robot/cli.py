"""``graspkit robot ...`` subcommands: the reachability study, and a reach check of a grasps file.

    graspkit robot reach-study --out docs/robot/          # Baxter and the UR5 side by side
    graspkit robot reach-study --placement-sweep          # where the UR5's tote stands
    graspkit robot check grasps.json --arm left [--cloud2base pose.json]   # default: the tote pose
    graspkit robot write-urdf baxter_tools.urdf --mount thesis
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import GraspkitError
from .workcell import CLOUD2BASE_HELP
from .arms import ROBOTS

__all__ = ["register"]


def _cmd_reach_study(args: argparse.Namespace) -> int:
    from .plot import plot_mounts, plot_reach_by_roll, plot_reach_map
    from .plot_compare import plot_compare_by_roll, plot_compare_map, plot_ur_cell
    from .study import reach_study, study_table

    from .ur_study import placement_sweep, placement_table, ur_ik_round_trip, ur_reach_study

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.placement_sweep:
        table = placement_table(placement_sweep("ur5", rng=args.seed))
        print(table)
        (out / "placement_sweep.md").write_text(table + "\n")
        return 0
    results = []
    for arm in args.arms if "baxter" in args.robots else ():
        t0 = time.perf_counter()
        r = reach_study(arm, spacing=args.spacing, height=args.height, roll_step_deg=args.roll_step, rng=args.seed)
        n = r.reachable["thesis"].size
        print(f"{arm} arm: {n} grasps x {len(r.reachable)} conditions in {time.perf_counter() - t0:.1f} s")
        results.append(r)
    trips: dict = {}
    for robot in (r for r in args.robots if r != "baxter"):
        t0 = time.perf_counter()
        r = ur_reach_study(robot, spacing=args.spacing, height=args.height, roll_step_deg=args.roll_step,
                           rng=args.seed)
        dt = time.perf_counter() - t0
        print(f"{robot}: {r.reachable['free_wrist'].size} grasps in {dt:.1f} s "
              f"({1e3 * dt / r.reachable['free_wrist'].size:.2f} ms per grasp)")
        results.append(r)
        trips[robot] = ur_ik_round_trip(robot, n=args.ik_trips, rng=args.seed)
        print(f"{robot} IK round trips: {trips[robot]}")
    table = study_table(results)
    print(table)
    (out / "reach_study.md").write_text(table + "\n")
    summary = {
        r.arm: {c: {"reachable": r.fraction(c), "same_grasp": r.fraction_same_grasp(c),
                    "near_half": r.far_near(c)[0], "far_half": r.far_near(c)[1],
                    "reasons": r.reason_counts(c)} for c in r.reachable}
        for r in results
    }
    summary.update({f"{k}_ik_round_trip": v for k, v in trips.items()})
    (out / "reach_study.json").write_text(json.dumps(summary, indent=2) + "\n")
    baxter = [r for r in results if r.arm in ("left", "right")]
    if baxter:
        print(f"figure: {plot_reach_map(baxter, out / 'reach_map.png')}")
        print(f"figure: {plot_reach_by_roll(baxter, out / 'reach_by_roll.png')}")
    if len(results) > len(baxter):
        print(f"figure: {plot_compare_map(results, out / 'reach_compare_map.png')}")
        print(f"figure: {plot_compare_by_roll(results, out / 'reach_compare_by_roll.png')}")
    if not args.no_mounts:
        if baxter:
            print(f"figure: {plot_mounts(out / 'mounts.png', 'left')}")
        for robot in trips:
            print(f"figure: {plot_ur_cell(out / f'{robot}_cell.png', robot)}")
    return 0


def load_cloud2base(text: str | None, robot: str = "baxter") -> np.ndarray:
    """The ``--cloud2base`` option: JSON text or file, ``"identity"``, or ``robot``'s work-cell tote pose."""
    if text is None:
        if robot != "baxter":
            from .arms import robot_workcell

            return robot_workcell(robot).tote2base
        from .workcell import default_cloud2base

        return default_cloud2base()
    if text.strip().lower() == "identity":
        return np.eye(4)
    p = Path(text)
    data = json.loads(p.read_text()) if p.is_file() else json.loads(text)
    arr = np.asarray(data.get("pose", data) if isinstance(data, dict) else data, dtype=np.float64)
    if arr.shape != (4, 4):
        raise GraspkitError(f"--cloud2base must be a 4x4 matrix (JSON), got shape {arr.shape}")
    return arr


def _cmd_check(args: argparse.Namespace) -> int:
    from ..grasp import Grasps
    from .reach import filter_reachable
    from .roll import compensate_roll

    grasps = Grasps.from_json(Path(args.file).read_text())
    c2b = load_cloud2base(args.cloud2base, robot=args.robot)
    if args.robot != "baxter":  # a free wrist: no roll compensation, the UR's own tool mount
        t0 = time.perf_counter()
        kept, rejected = filter_reachable(grasps, robot=args.robot, cloud2base=c2b)
        who = f"the {args.robot} ({kept.info['robot']})"
    else:
        if args.compensate != "none":
            grasps = compensate_roll(grasps, args.arm, cloud2base=c2b, mount=args.mount, method=args.compensate)
        t0 = time.perf_counter()
        kept, rejected = filter_reachable(grasps, args.arm, cloud2base=c2b, mount=args.mount)
        who = f"the {args.arm} arm ({args.mount} mount)"
    dt = time.perf_counter() - t0
    print(f"{len(kept)} of {len(grasps)} grasps reachable by {who} in {dt * 1e3:.0f} ms")
    for i, why, detail in zip(rejected.meta.get("source_index", []), rejected.meta.get("reject_reason", []),
                              rejected.meta.get("reject_detail", [])):
        print(f"  grasp {int(i):>3}: {why} ({detail})")
    if args.json:
        Path(args.json).write_text(kept.to_json(indent=2))
        print(f"reachable grasps written to {args.json}")
    return 0


def _cmd_write_urdf(args: argparse.Namespace) -> int:
    from .baxter import default_mount, write_urdf

    mounts = {arm: default_mount(arm, args.mount) for arm in ("left", "right")}
    out = write_urdf(args.out, mounts, absolute_meshes=args.absolute_meshes)
    print(f"URDF with left_tool and right_tool ({args.mount} mounts) written to {out}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``graspkit robot`` and its subcommands."""
    p = subparsers.add_parser("robot", help="Baxter and UR5 reachability: study, grasp checks")
    sub = p.add_subparsers(dest="robot_command", required=True)

    s = sub.add_parser("reach-study", help="fraction of top-down tote grasps Baxter and the UR5 reach, with figures")
    s.add_argument("--out", default="docs/robot", help="folder for the table, JSON and figures")
    s.add_argument("--arms", nargs="+", default=["left", "right"], choices=["left", "right"], help="Baxter's arms")
    s.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=list(ROBOTS),
                   help="robots side by side on the same tote grasps (default both)")
    s.add_argument("--ik-trips", type=int, default=600, help="UR IK round trips to measure (random configurations)")
    s.add_argument("--placement-sweep", action="store_true",
                   help="only measure the UR5's reach for candidate tote placements (the UR cell's choice)")
    s.add_argument("--spacing", type=float, default=0.05, help="grid step over the tote floor (m)")
    s.add_argument("--height", type=float, default=0.05, help="grasp height above the tote floor (m)")
    s.add_argument("--roll-step", type=float, default=15.0, help="roll step (degrees)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--no-mounts", action="store_true", help="skip the mount figures (Baxter's mounts, the UR cell)")
    s.set_defaults(func=_cmd_reach_study)

    c = sub.add_parser("check", help="filter a grasps JSON file (graspkit plan --json) by reachability")
    c.add_argument("file")
    c.add_argument("--robot", default="baxter", choices=list(ROBOTS),
                   help="baxter (default) or the free-wrist ur5 with the wide gripper")
    c.add_argument("--arm", default="left", choices=["left", "right"], help="Baxter's arm")
    c.add_argument("--mount", default="thesis", choices=["thesis", "stock"])
    c.add_argument("--cloud2base", default=None, help=CLOUD2BASE_HELP)
    c.add_argument("--compensate", default="general", choices=["none", "general", "thesis"])
    c.add_argument("--json", default=None, metavar="OUT", help="write the reachable grasps here")
    c.set_defaults(func=_cmd_check)

    w = sub.add_parser("write-urdf", help="write Baxter's URDF with the tool links added")
    w.add_argument("out")
    w.add_argument("--mount", default="thesis", choices=["thesis", "stock"])
    w.add_argument("--absolute-meshes", action="store_true", help="file paths instead of package:// URIs")
    w.set_defaults(func=_cmd_write_urdf)
