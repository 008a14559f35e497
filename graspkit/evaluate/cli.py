"""``graspkit evaluate``: simulated isolated-item trials of one or more strategies.

Examples
--------
``graspkit evaluate --planner cna --gripper vacuum --items all --attempts 10 --out results/``
``graspkit evaluate --planner cna,cna --gripper vacuum,pincher --items compatible --quick``
``graspkit evaluate --calibration --items all --attempts 12 --out docs/robust``
``graspkit evaluate --items all --attempts 5 --workers 2 --out results/`` (two local processes)
``graspkit evaluate --items all --attempts 10 --scheduler tcp://host:8786 --out results/ --resume``

Each attempt's record is appended to ``OUT/trials_<planner>_<gripper>.jsonl`` the moment it
finishes; ``--resume`` reruns only the attempts missing from it.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

__all__ = ["register"]

#: Items of ``--quick`` when the selection is "all": a book, a box and a porous cup.
QUICK_ITEMS = ("composition_book", "expo_eraser", "mesh_cup")


def _split(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _obstacle_kw(args: argparse.Namespace) -> dict[str, bool]:
    """``{"obstacles": ...}`` when the flag is given, else nothing (the library's default)."""
    return {} if args.obstacles is None else {"obstacles": bool(args.obstacles)}


def _cmd_calibration(args: argparse.Namespace) -> int:
    from .calibration import CALIBRATION_STRATEGIES, run_calibration, write_calibration
    from .imprecision import ImprecisionParams

    strategies = CALIBRATION_STRATEGIES
    if args.planner or args.gripper:
        strategies = tuple(_pairs(args.planner or "cna", args.gripper or "vacuum"))
    angle = 2.0 if args.angle_error_deg is None else args.angle_error_deg
    noise = ImprecisionParams(position_error_m=args.position_error_cm / 100, angle_error_deg=angle)
    t0 = time.perf_counter()
    run = run_calibration(strategies, args.items, args.attempts, rng=args.seed, noise=noise, **_obstacle_kw(args),
                          progress=None if not args.no_progress else False, workers=args.workers,
                          scheduler=args.scheduler)
    obstacles = run.config["obstacles"]
    out = args.out or "docs/robust"
    cmd = (f"graspkit evaluate --calibration --items {args.items} --attempts {args.attempts} --seed {args.seed}"
           f" --position-error-cm {args.position_error_cm:g} --angle-error-deg {angle:g}"
           f"{'' if obstacles else ' --no-obstacles'} --out {out}")
    if args.planner or args.gripper:
        cmd += f" --planner {args.planner or 'cna'} --gripper {args.gripper or 'vacuum'}"
    paths = write_calibration(run, out, command=cmd, figure=not args.no_figures)
    s = run.summary()
    for lab, v in list(s["strategies"].items()) + [("pooled", s["pooled"])]:
        ece = "n/a" if v["ece"] is None else f"{v['ece']:.3f}"
        brier = "n/a" if v["brier"] is None else f"{v['brier']:.3f}"
        print(f"{lab:<22} executed with p_success {v['n']:>5}  Brier {brier}  ECE {ece}")
    print(f"wall time {time.perf_counter() - t0:.1f} s; written to {out}:")
    for name, p in paths.items():
        print(f"  {name}: {p}")
    return 0


def _pairs(planner: str, gripper: str) -> list[tuple[str, str]]:
    from ..errors import InvalidParameterError

    planners, grippers = _split(planner), _split(gripper)
    if len(planners) != len(grippers):
        if len(planners) == 1:
            planners *= len(grippers)
        elif len(grippers) == 1:
            grippers *= len(planners)
        else:
            raise InvalidParameterError(f"--planner ({len(planners)}) and --gripper ({len(grippers)}) lists differ in length")
    return list(zip(planners, grippers))


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import InvalidParameterError
    from .reports import _slug, results_markdown, write_report
    from .trials import ImprecisionParams, isolated_trials, resolve_items

    if args.calibration:
        return _cmd_calibration(args)
    out = args.out or "graspkit_evaluation"
    pairs = _pairs(args.planner or "cna", args.gripper or "vacuum")
    params: dict[str, Any] = {}
    for item in args.param or ():
        if "=" not in item:
            raise InvalidParameterError(f"--param expects NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        try:
            params[k.strip()] = json.loads(v)
        except json.JSONDecodeError:
            params[k.strip()] = v
    attempts = args.attempts
    angle = 1.0 if args.angle_error_deg is None else args.angle_error_deg
    noise = ImprecisionParams(position_error_m=args.position_error_cm / 100, angle_error_deg=angle)
    results = []
    t0 = time.perf_counter()
    for planner, gripper in pairs:
        items: Any = args.items
        n_attempts = attempts
        if args.quick:
            names = resolve_items(items, gripper)
            quick = [n for n in QUICK_ITEMS if n in names] if args.items.strip().lower() == "all" else []
            items = (quick or names)[:3]
            n_attempts = min(attempts, 2)
        journal = Path(out) / f"trials_{_slug(planner)}_{_slug(gripper)}.jsonl"
        run: Any = planner
        if planner.lower() == "picker":  # the Picker chooses the gripper itself; judged with the one it chose
            from ..strategy.picker import picker_unnamed as run
        res = isolated_trials(run, items, gripper, n_attempts, rng=args.seed, robot=True if args.robot else None,
                              noise=noise, planner_params=params, **_obstacle_kw(args),
                              progress=None if not args.no_progress else False, workers=args.workers,
                              scheduler=args.scheduler, journal=journal, resume=args.resume)
        results.append(res)
    wall = time.perf_counter() - t0
    paths = write_report(results, out, figures=not args.no_figures)
    print(results_markdown(results), end="")
    print(f"\nwall time {wall:.1f} s; written to {out}:")
    for name, p in paths.items():
        print(f"  {name}: {p}")
    return 0


def register(subparsers: Any) -> None:
    """Add the ``evaluate`` subcommand to the ``graspkit`` parser."""
    p = subparsers.add_parser("evaluate", help="simulated grasp-and-lift trials (thesis chapter 4 protocol)",
                              description="Isolated-item trials in simulation: scene, render, segment, plan, "
                                          "grasp and lift with robot imprecision; per-item success and failure "
                                          "reasons as markdown, JSON and figures.")
    p.add_argument("--planner", default=None,
                   help="planner name(s), comma separated (cna, haf, agile, centroid, or picker: Picker().plan with no item "
                        "name, which chooses the gripper); default cna, or with "
                        "--calibration every planner")
    p.add_argument("--gripper", default=None, help="gripper name(s), comma separated, paired with --planner "
                                                   "(default vacuum)")
    p.add_argument("--items", default="all", help="'all', 'compatible' (thesis Table 4.1) or comma-separated names")
    p.add_argument("--attempts", type=int, default=10, help="attempts per item (thesis: 10)")
    p.add_argument("--out", default=None, help="output folder for results.md/json and figures "
                                               "(default graspkit_evaluation; with --calibration docs/robust)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="3 items x 2 attempts (a smoke run)")
    p.add_argument("--robot", action="store_true", help="filter grasps by Baxter reachability (graspkit.robot)")
    p.add_argument("--position-error-cm", type=float, default=1.0, help="mean robot position error (cm)")
    p.add_argument("--angle-error-deg", type=float, default=None,
                   help="mean robot orientation error (deg; default 1, with --calibration 2)")
    p.add_argument("--obstacles", action=argparse.BooleanOptionalAction, default=None,
                   help="pass the planners the rest of the frame as obstacles= (default: isolated_trials' default)")
    p.add_argument("--calibration", action="store_true",
                   help="calibration of p_success: every planner (cna+vacuum, cna+pincher, haf+pincher, agile+pincher, "
                        "centroid+vacuum) on --items, no reachability filter; writes calibration.png/.md/.json")
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="planner parameter")
    p.add_argument("--workers", type=int, default=1,
                   help="local worker processes (default 1: this process); with --scheduler local, the cluster size")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the attempts on a Dask cluster: 'tcp://host:8786' or 'local' (needs graspkit[distributed])")
    p.add_argument("--resume", action="store_true",
                   help="keep the attempts already in OUT/trials_<planner>_<gripper>.jsonl and run the rest")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_evaluate)

