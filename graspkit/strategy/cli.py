"""``graspkit train selector`` and ``graspkit pick``.

References
----------
Thesis section 4.1.4 (Table 4.7) and 6.2 (a learned selector).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from ..robot.workcell import CLOUD2BASE_HELP

__all__ = ["register"]


def _cmd_train_selector(args: argparse.Namespace) -> int:
    from .selector import default_selector_path
    from .train_selector import train_selector

    t0 = time.perf_counter()

    def say(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", flush=True)

    out = args.out or default_selector_path()
    items = args.items.split(",") if args.items else None
    side = train_selector(out, seed=args.seed, attempts=args.attempts, items=items, C=args.C,
                          data_path=args.data, from_data=args.from_data, progress=say)
    ev = side["held_out_items_evaluation"]
    print(f"selector written to {out}")
    print(f"held-out items, first-choice success: selector {ev['selector_first_choice']:.1%}, "
          f"Table 4.7 {ev['table_4_7_first_choice']:.1%}, always CNA+vacuum {ev['always_cna_vacuum']:.1%}, "
          f"oracle {ev['oracle_any_strategy']:.1%} ({ev['graspable_segments']} segments)")
    return 0


def _cmd_pick(args: argparse.Namespace) -> int:
    from ..cli import grasp_table
    from ..cloud.io import read_cloud
    from .picker import Picker
    from .selector import LearnedSelector

    from ..errors import ModelFileError

    cloud = read_cloud(args.file)
    selector = None
    if args.item is None:
        try:
            selector = LearnedSelector.load(up=args.up)
        except ModelFileError as exc:
            print(f"no learned selector ({exc}); using the default order")
    reachability = None
    if args.reachable:
        from ..robot.cli import load_cloud2base

        reachability = Picker.baxter_reachability(load_cloud2base(args.cloud2base))
    picker = Picker(selector=selector, up=args.up, rng=args.seed, reachability=reachability)
    plan = picker.plan(cloud, item=args.item)
    if args.json:
        doc = {"strategy": plan.strategy.to_dict() if plan.strategy else None,
               "trace": [{"strategy": t.strategy.to_dict(), "n_grasps": t.n_grasps, "reason": t.reason,
                          "time_s": t.time_s} for t in plan.trace],
               "grasps": plan.grasps.top(args.top).to_dict()}
        print(json.dumps(doc, indent=2))
        return 0
    print(plan.summary())
    if plan.strategy is not None:
        print(f"\nchosen: {plan.strategy.label} {dict(plan.strategy.params) or ''}")
    print(grasp_table(plan.grasps, top=args.top))
    return 0


def register(subparsers: Any) -> None:
    from ..cli import train_subparsers

    p = train_subparsers(subparsers).add_parser(
        "selector", help="regenerate the learned planner selector (graspkit/data/selector.npz)",
        description="Render item segments, run every candidate strategy, label with the outcome model, "
                    "evaluate on held-out items and fit the shipped selector.")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--attempts", type=int, default=6, help="rendered scenes per item")
    p.add_argument("--items", default=None, help="comma-separated item names (default: all 40)")
    p.add_argument("--C", type=float, default=None,
                   help="inverse regularisation of the logistic models (default: chosen by grouped CV)")
    p.add_argument("--out", default=None, help="output .npz (default: the package's data folder)")
    p.add_argument("--data", default=None, help="also save the collected features/labels here (.npz)")
    p.add_argument("--from-data", default=None, help="reuse features/labels saved with --data (no trials)")
    p.set_defaults(func=_cmd_train_selector)

    p = subparsers.add_parser("pick", help="plan a pick with the strategy table or the learned selector")
    p.add_argument("file")
    p.add_argument("--item", default=None, help="ARC'17 item name (default: the learned selector decides)")
    p.add_argument("--up", type=float, nargs=3, default=(0.0, 0.0, 1.0), metavar=("X", "Y", "Z"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--top", type=int, default=5)
    p.add_argument("--reachable", action="store_true",
                   help="keep only grasps Baxter reaches (needs the robot extra), at --cloud2base")
    p.add_argument("--cloud2base", default=None, help=CLOUD2BASE_HELP)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_pick)
