"""``graspkit experiments``: reproduce the thesis's chapter 4 in simulation.

Examples
--------
``graspkit experiments --out docs/experiments/``
``graspkit experiments --out /tmp/ch4 --quick``
``graspkit experiments --out /tmp/ch4 --attempts 5 --items crayons,duct_tape,balloons``
``graspkit experiments --out docs/experiments --stages future --merge`` (AGILE vs HAF with ``wide``)
``graspkit worlds --attempts 3 --workers 2 --out docs/robust/worlds.md`` (the robust pick against the
nominal one, in the default world and a harsh one)
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register"]


def _cmd_experiments(args: argparse.Namespace) -> int:
    from .report import summary, write_experiments
    from pathlib import Path

    from .runner import ExperimentParams, load_experiments, quick_params, run_experiments

    if args.render_only:
        from .runner import selector_summary

        res = load_experiments(Path(args.out) / "experiments.json")
        res.selector = selector_summary()  # the selector's sidecar as it is now (nothing of it is re-measured)
        paths = write_experiments(res, args.out, figures=not args.no_figures)
        print(f"rewrote {len(paths)} files from {Path(args.out) / 'experiments.json'}; index: {paths['index']}")
        return 0
    items = tuple(s.strip() for s in ",".join(args.items or ()).split(",") if s.strip()) or None
    if args.quick:
        params = quick_params(seed=args.seed, items=items, attempts=args.attempts or 2)
        if args.stages:
            from dataclasses import replace

            params = replace(params, stages=tuple(x.strip() for x in args.stages.split(",") if x.strip()))
    else:
        kw: dict[str, Any] = {"seed": args.seed, "items": items}
        if args.attempts:
            kw["attempts"] = args.attempts
        if args.oracle_placements:
            kw["oracle_placements"] = args.oracle_placements
        if args.oracle_candidates:
            kw["oracle_candidates"] = args.oracle_candidates
        if args.clutter_rounds:
            kw["clutter_rounds"] = args.clutter_rounds
        if args.stow_runs:
            kw["stow_runs"] = args.stow_runs
        if args.future_attempts:
            kw["future_attempts"] = args.future_attempts
        if args.future_totes is not None:
            kw["future_totes"] = args.future_totes
        if args.stages:
            kw["stages"] = tuple(x.strip() for x in args.stages.split(",") if x.strip())
        kw["position_error_m"] = args.position_error_cm / 100.0
        kw["angle_error_deg"] = args.angle_error_deg
        if args.obstacles is not None:
            kw["obstacles"] = bool(args.obstacles)
        params = ExperimentParams(**kw)
    progress = False if args.no_progress else (True if args.progress else None)
    res = run_experiments(params, progress=progress, workers=args.workers, scheduler=args.scheduler)
    if args.merge:
        from .runner import merge_results

        res = merge_results(load_experiments(Path(args.out) / "experiments.json"), res)
    paths = write_experiments(res, args.out, figures=not args.no_figures)
    s = summary(res)
    for lab, v in s["strategies"].items():
        ref = "" if v["thesis"] != v["thesis"] else f" (thesis {v['thesis']:.2f})"
        a = v["achievable"]
        share = "" if not a["items"] else f"  share of the achievable {a['share']:5.1f}% ({a['items']} items)"
        print(f"{lab:<18} {v['items']:>2} items  average {v['all']:6.2f}%{ref}{share}")
    c = s["combined"]
    print(f"combined scheme: {c['picked_pct']:.1f}% of attempts over {c['graspable_items']} graspable items "
          f"(first try {c['first_try_pct']:.1f}%)")
    if res.future.get("present"):
        from .future_report import future_goal_line

        print(future_goal_line(res.future))
    print(f"wall time {res.wall_s:.1f} s; index: {paths['index']}")
    return 0


def _cmd_worlds(args: argparse.Namespace) -> int:
    from .worlds import robust_vs_nominal, worlds_markdown, write_worlds

    items = [s.strip() for s in args.items.split(",") if s.strip()] if args.items else None
    res = robust_vs_nominal(attempts=args.attempts, seed=args.seed, workers=args.workers, items=items)
    print(worlds_markdown(res))
    if args.out:
        print(f"written to {write_worlds(res, args.out)} (and .json)")
    return 0


def _register_worlds(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "worlds", help="the robust pick against the nominal one, in the default world and a harsh one",
        description="Every isolated-item strategy with the nominal pick and with the defaults, in the simulator's "
                    "default world and in a harsh one (clean segments, Kinect v2 depth noise, 1.5 cm / 3 deg of arm "
                    "error); graspkit.experiments.worlds.")
    p.add_argument("--attempts", type=int, default=3, help="attempts per item (default 3)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="local worker processes of the trials (default 1)")
    p.add_argument("--items", default=None, help="comma-separated item names (default: each strategy's own)")
    p.add_argument("--out", default=None, help="write the markdown table here, and the numbers beside it as .json")
    p.set_defaults(func=_cmd_worlds)


def register(subparsers: Any) -> None:
    """Add the ``experiments`` and ``worlds`` subcommands to the ``graspkit`` parser (each unless present)."""
    if "worlds" not in subparsers.choices:
        _register_worlds(subparsers)
    if "experiments" in subparsers.choices:
        return
    p = subparsers.add_parser(
        "experiments", help="reproduce the thesis's chapter 4 in simulation (tables, figures, goals)",
        description="Table 4.1 from an oracle pose search, Tables 4.3-4.7, Figures 4.2 and 4.4-4.8, AGILE vs HAF, "
                    "the combined try-twice scheme, clutter and stow results; markdown, PNG and JSON.")
    p.add_argument("--out", default="docs/experiments", help="output folder (index.md, tables, figures, JSON)")
    p.add_argument("--quick", action="store_true", help="CI mode: 3 items, at most 2 attempts, a small oracle")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--attempts", type=int, default=None, help="attempts per item and strategy (default 10)")
    p.add_argument("--items", action="append", metavar="NAMES",
                   help="restrict to these items (comma separated, repeatable; default all 40)")
    p.add_argument("--oracle-placements", type=int, default=None, help="placements per item in the Table 4.1 oracle")
    p.add_argument("--oracle-candidates", type=int, default=None, help="candidate poses per sampler and placement")
    p.add_argument("--clutter-rounds", type=int, default=None, help="totes per policy in the clutter test (default 10)")
    p.add_argument("--stow-runs", type=int, default=None, help="15-minute stow runs per policy (default 2)")
    p.add_argument("--position-error-cm", type=float, default=1.0, help="mean robot position error (cm)")
    p.add_argument("--angle-error-deg", type=float, default=1.0, help="mean robot orientation error (deg)")
    p.add_argument("--obstacles", action=argparse.BooleanOptionalAction, default=None,
                   help="the trials pass the planners the rest of the frame as obstacles= (default on)")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--stages", default=None,
                   help="measure only these parts: comma-separated subset of "
                        "oracle,strategies,comparison,clutter,future")
    p.add_argument("--future-attempts", type=int, default=None,
                   help="attempts per item in the future stage (AGILE vs HAF, wide; default --attempts)")
    p.add_argument("--future-totes", type=int, default=None,
                   help="totes per planner and robot in the future stage's clutter run (default 3)")
    p.add_argument("--merge", action="store_true",
                   help="merge the measured stages into the run saved in OUT/experiments.json (the rest is kept)")
    p.add_argument("--render-only", action="store_true",
                   help="rewrite the pages and figures from OUT/experiments.json without running anything")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--progress", action="store_true", help="show the progress bar even when stderr is not a terminal")
    p.add_argument("--workers", type=int, default=1, help="local worker processes of the Table 4.1 oracle (default 1)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the Table 4.1 oracle on a Dask cluster: 'tcp://host:8786' or 'local'")
    p.set_defaults(func=_cmd_experiments)

