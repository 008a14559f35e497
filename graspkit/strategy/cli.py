"""``graspkit pick``: plan a pick with the strategy table or the learned selector.

References
----------
Thesis section 4.1.4 (Table 4.7) and 6.2 (a learned selector).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from .._cli_util import grasp_table
from ..robot.workcell import CLOUD2BASE_HELP

__all__ = ["register"]


def _cmd_pick(args: argparse.Namespace) -> int:
    from ..cloud.io import read_cloud
    from ..errors import ModelFileError
    from .picker import Picker
    from .selector import LearnedSelector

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
    """Add ``pick``."""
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
