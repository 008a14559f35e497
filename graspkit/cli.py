"""The ``graspkit`` command.

Subcommands: ``info``, ``plan``, ``demo``, plus those that feature packages add through a
``register(subparsers)`` function in their own ``cli`` module (see ``_FEATURE_CLIS``).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
import time
from importlib import resources
from typing import Any, Sequence

import numpy as np

from .errors import GraspkitError, ModelFileError

__all__ = ["main"]

# Feature packages that contribute subcommands; missing ones are skipped.
_FEATURE_CLIS = (
    "graspkit.evaluate.cli",
    "graspkit.haf.cli",
    "graspkit.agile.cli",
    "graspkit.robot.cli",
    "graspkit.strategy.cli",
    "graspkit.experiments.cli",
    "graspkit.viz.cli",  # ros: graspkit view
)


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _parse_params(items: Sequence[str] | None) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for item in items or ():
        if "=" not in item:
            raise GraspkitError(f"--param expects NAME=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        params[key.strip()] = _parse_value(value)
    return params


def _fmt_vec(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def grasp_table(grasps: Any, top: int | None = None) -> str:
    """A plain-text table of grasps: rank, score, position, approach, closing, width."""
    rows = [f"{'#':>3}  {'score':>9}  {'position (m)':<26}  {'approach z':<26}  {'closing x':<26}  {'width':>6}"]
    for i, g in enumerate(grasps):
        if top is not None and i >= top:
            break
        width = "" if not np.isfinite(g.width) else f"{g.width:.3f}"
        rows.append(f"{i:>3}  {g.score:>9.4f}  {_fmt_vec(g.position):<26}  {_fmt_vec(g.approach):<26}  "
                    f"{_fmt_vec(g.closing):<26}  {width:>6}")
    if not len(grasps):
        rows.append(f"  (no grasp: {grasps.reason or 'empty'})")
    return "\n".join(rows)


def _cmd_info(args: argparse.Namespace) -> int:
    from .cloud.io import read_cloud
    from .viz import cli as viz_cli  # ros: bags

    if viz_cli.is_bag_path(args.file):  # ros: bags
        return viz_cli.cmd_info_bag(args)  # ros: bags
    cloud = read_cloud(args.file)
    n_finite = int(cloud.finite_mask.sum())
    print(f"file:       {args.file}")
    print(f"points:     {len(cloud)} ({n_finite} finite)")
    print(f"organized:  {'yes, %d x %d' % (cloud.width, cloud.height) if cloud.is_organized else 'no'}")
    print(f"fields:     x y z {' '.join(cloud.field_names())}".rstrip())
    if n_finite:
        lo, hi = cloud.bounds()
        print(f"bounds min: {_fmt_vec(lo)}")
        print(f"bounds max: {_fmt_vec(hi)}")
        print(f"extent:     {_fmt_vec(hi - lo)}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from .cloud.io import read_cloud
    from .planners import plan_grasps
    from .viz import cli as viz_cli  # ros: bags, --out, --bag-out, --export

    if viz_cli.wants_plan(args) and not args.plot:  # ros: bags, --out, --bag-out, --export
        return viz_cli.cmd_plan(args)  # ros: bags, --out, --bag-out, --export
    cloud = read_cloud(args.file)
    params = _parse_params(args.param)
    t0 = time.perf_counter()
    grasps = plan_grasps(cloud, method=args.method, gripper=args.gripper, rng=args.seed, up=args.up, **params)
    dt = time.perf_counter() - t0
    if args.plot:
        module = importlib.import_module(f"graspkit.{args.method.lower()}")
        if not hasattr(module, "plot"):
            raise GraspkitError(f"method {args.method!r} has no --plot figure")
        module.plot(cloud, args.plot, gripper=args.gripper, up=args.up, rng=args.seed, **params)
    if args.json:
        print(grasps.top(args.top).to_json(indent=2))
    else:
        print(f"{grasps.method} / {grasps.gripper}: {len(grasps)} grasp(s) in {dt * 1e3:.1f} ms")
        print(grasp_table(grasps, top=args.top))
        if args.plot:
            print(f"figure written to {args.plot}")
    return 0


def demo_cloud_path() -> Any:
    """Path of the bundled real cloud used by ``graspkit demo``."""
    return resources.files("graspkit") / "data" / "demo_pcd2.pcd"


def _cmd_demo(args: argparse.Namespace) -> int:
    from .cloud.io import read_cloud
    from .planners import DEFAULT_GRIPPER, available_planners, plan_grasps

    path = demo_cloud_path()
    with resources.as_file(path) as p:
        cloud = read_cloud(p)
    lo, hi = cloud.bounds()
    print(f"graspkit demo: {len(cloud)} points of a real object (haf_grasping pcd2.pcd, BSD-3-Clause)")
    print(f"extent {_fmt_vec(hi - lo)} m, robot frame, z up\n")
    runs = []
    for name in available_planners():
        grippers = [DEFAULT_GRIPPER.get(name, "pincher")]
        if name == "cna":
            grippers.append("pincher")
        if name == "haf":
            grippers.append("wide")
        for gripper in grippers:
            try:
                plan_grasps(cloud, method=name, gripper=gripper, rng=0)  # warm-up (imports, model load)
            except ModelFileError as exc:  # a planner installed without its trained model
                runs.append((name, gripper, None, str(exc)))
                continue
            t0 = time.perf_counter()
            grasps = plan_grasps(cloud, method=name, gripper=gripper, rng=0)
            runs.append((name, gripper, grasps, time.perf_counter() - t0))
    header = f"{'planner':<9} {'gripper':<8} {'grasps':>6} {'time ms':>8}  {'best position (m)':<26} {'approach':<26} {'score':>8}"
    print(header)
    print("-" * len(header))
    for name, gripper, grasps, dt in runs:
        if grasps is None:
            print(f"{name:<9} {gripper:<8} {'-':>6} {'-':>8}  unavailable: {dt}")
        elif len(grasps):
            best = grasps[0]
            print(f"{name:<9} {gripper:<8} {len(grasps):>6} {dt * 1e3:>8.1f}  {_fmt_vec(best.position):<26} "
                  f"{_fmt_vec(best.approach):<26} {best.score:>8.4f}")
        else:
            print(f"{name:<9} {gripper:<8} {0:>6} {dt * 1e3:>8.1f}  no grasp: {grasps.reason}")
    return 0


def train_subparsers(subparsers: Any) -> Any:
    """The subparsers of the shared ``graspkit train`` group, created on first use.

    Feature packages add ``graspkit train <model>`` through this, so that several of them can
    share one ``train`` command.
    """
    train = getattr(subparsers, "_name_parser_map", {}).get("train")
    if train is None:
        train = subparsers.add_parser("train", help="train the learned models shipped with graspkit")
        train.set_defaults(func=lambda a: train.print_help() or 0)
    sub = getattr(train, "_graspkit_sub", None)
    if sub is None:
        sub = train.add_subparsers(dest="train_command")
        train._graspkit_sub = sub
    return sub


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="graspkit", description="Robot grasps from 3D point clouds.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("info", help="describe a point-cloud file")
    p.add_argument("file")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("plan", help="plan grasps on a point-cloud file")
    p.add_argument("file")
    p.add_argument("--method", default="cna", help="cna, haf, agile or centroid")
    p.add_argument("--gripper", default=None, help="vacuum or pincher (default: per method)")
    p.add_argument("--up", type=float, nargs=3, default=(0.0, 0.0, 1.0), metavar=("X", "Y", "Z"),
                   help="direction against gravity in the cloud frame")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--top", type=int, default=10, help="how many grasps to print")
    p.add_argument("--json", action="store_true", help="print grasps as JSON")
    p.add_argument("--plot", default=None, metavar="PNG", help="write the planner's figure")
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="planner parameter")
    importlib.import_module("graspkit.viz.cli").add_plan_arguments(p)  # ros: bag and output options
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser("demo", help="plan grasps on a bundled real cloud with every planner")
    p.set_defaults(func=_cmd_demo)

    for module_name in _FEATURE_CLIS:
        try:
            found = importlib.util.find_spec(module_name) is not None
        except ModuleNotFoundError:  # the feature package itself is absent
            found = False
        if found:
            importlib.import_module(module_name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GraspkitError as exc:
        print(f"graspkit: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # missing file, a directory, no permission
        print(f"graspkit: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
