"""``graspkit evaluate``: simulated isolated-item trials of one or more strategies.

Examples
--------
``graspkit evaluate --planner cna --gripper vacuum --items all --attempts 10 --out results/``
``graspkit evaluate --planner cna,cna --gripper vacuum,pincher --items compatible --quick``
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


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from ..errors import InvalidParameterError
    from pathlib import Path

    from .reports import _slug, results_markdown, write_report
    from .trials import ImprecisionParams, isolated_trials, resolve_items

    planners, grippers = _split(args.planner), _split(args.gripper)
    if len(planners) != len(grippers):
        if len(planners) == 1:
            planners *= len(grippers)
        elif len(grippers) == 1:
            grippers *= len(planners)
        else:
            raise InvalidParameterError(f"--planner ({len(planners)}) and --gripper ({len(grippers)}) lists differ in length")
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
    noise = ImprecisionParams(position_error_m=args.position_error_cm / 100, angle_error_deg=args.angle_error_deg)
    results = []
    t0 = time.perf_counter()
    for planner, gripper in zip(planners, grippers):
        items: Any = args.items
        n_attempts = attempts
        if args.quick:
            names = resolve_items(items, gripper)
            quick = [n for n in QUICK_ITEMS if n in names] if args.items.strip().lower() == "all" else []
            items = (quick or names)[:3]
            n_attempts = min(attempts, 2)
        journal = Path(args.out) / f"trials_{_slug(planner)}_{_slug(gripper)}.jsonl"
        res = isolated_trials(planner, items, gripper, n_attempts, rng=args.seed, robot=True if args.robot else None,
                              noise=noise, planner_params=params,
                              progress=None if not args.no_progress else False, workers=args.workers,
                              scheduler=args.scheduler, journal=journal, resume=args.resume)
        results.append(res)
    wall = time.perf_counter() - t0
    paths = write_report(results, args.out, figures=not args.no_figures)
    print(results_markdown(results), end="")
    print(f"\nwall time {wall:.1f} s; written to {args.out}:")
    for name, p in paths.items():
        print(f"  {name}: {p}")
    return 0


def register(subparsers: Any) -> None:
    """Add the ``evaluate`` subcommand to the ``graspkit`` parser."""
    p = subparsers.add_parser("evaluate", help="simulated grasp-and-lift trials (thesis chapter 4 protocol)",
                              description="Isolated-item trials in simulation: scene, render, segment, plan, "
                                          "grasp and lift with robot imprecision; per-item success and failure "
                                          "reasons as markdown, JSON and figures.")
    p.add_argument("--planner", default="cna", help="planner name(s), comma separated (cna, haf, agile, centroid)")
    p.add_argument("--gripper", default="vacuum", help="gripper name(s), comma separated, paired with --planner")
    p.add_argument("--items", default="all", help="'all', 'compatible' (thesis Table 4.1) or comma-separated names")
    p.add_argument("--attempts", type=int, default=10, help="attempts per item (thesis: 10)")
    p.add_argument("--out", default="graspkit_evaluation", help="output folder for results.md/json and figures")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="3 items x 2 attempts (a smoke run)")
    p.add_argument("--robot", action="store_true", help="filter grasps by Baxter reachability (graspkit.robot)")
    p.add_argument("--position-error-cm", type=float, default=1.0, help="mean robot position error (cm)")
    p.add_argument("--angle-error-deg", type=float, default=1.0, help="mean robot orientation error (deg)")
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

