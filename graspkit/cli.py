"""The ``graspkit`` command.

Subcommands: ``info``, ``plan``, ``demo``, plus those that feature packages add through a
``register(subparsers)`` function in their own ``cli`` module (see ``COMMANDS``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from importlib import resources
from typing import Any, Sequence

from ._cli_util import fmt_vec
from ._cli_util import grasp_table, parse_params
from .errors import GraspkitError, ModelFileError

__all__ = ["main", "build_parser", "grasp_table", "demo_cloud_path"]

#: Feature subcommands: name -> (module with a ``register(subparsers)`` function, one-line help).
#: Only the module of the command being run is imported; the others appear in ``--help`` by name.
COMMANDS: dict[str, tuple[str, str]] = {
    "evaluate": ("graspkit.evaluate.cli", "simulated grasp-and-lift trials (thesis chapter 4 protocol)"),
    "train": ("graspkit.training.cli", "train the learned models shipped with graspkit"),
    "robot": ("graspkit.robot.cli", "Baxter and UR5 reachability: study, grasp checks"),
    "pick": ("graspkit.strategy.cli", "plan a pick with the strategy table or the learned selector"),
    "experiments": ("graspkit.experiments.cli", "reproduce the thesis's chapter 4 in simulation (tables, figures, goals)"),
    "worlds": ("graspkit.experiments.cli", "the robust pick against the nominal one, in the default world and a harsh one"),
    "view": ("graspkit.viz.cli", "serve a 3D view of a cloud and its grasps on localhost (viser)"),
}

#: Methods with a ``--plot`` figure: name -> ``"module:function"``.
FIGURES = {"cna": "graspkit.cna:plot", "haf": "graspkit.haf:plot", "agile": "graspkit.agile:plot"}


def _plot_function(method: str) -> Any:
    """The figure function of ``method``, or a one-line error when the method has none."""
    target = FIGURES.get(method.lower())
    if target is None:
        raise GraspkitError(f"method {method!r} has no --plot figure (figures: {', '.join(sorted(FIGURES))})")
    module_name, func_name = target.split(":")
    return getattr(importlib.import_module(module_name), func_name)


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
        print(f"bounds min: {fmt_vec(lo)}")
        print(f"bounds max: {fmt_vec(hi)}")
        print(f"extent:     {fmt_vec(hi - lo)}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from .cloud.io import read_cloud
    from .planners import plan_grasps
    from .viz import cli as viz_cli  # ros: bags, --out, --bag-out, --export

    if viz_cli.wants_plan(args) and not args.plot:  # ros: bags, --out, --bag-out, --export
        return viz_cli.cmd_plan(args)  # ros: bags, --out, --bag-out, --export
    cloud = read_cloud(args.file)
    params = parse_params(args.param)
    plot = _plot_function(args.method) if args.plot else None
    t0 = time.perf_counter()
    grasps = plan_grasps(cloud, method=args.method, gripper=args.gripper, rng=args.seed, up=args.up, **params)
    dt = time.perf_counter() - t0
    if plot is not None:
        plot(cloud, args.plot, gripper=args.gripper, up=args.up, rng=args.seed, **params)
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
    print(f"extent {fmt_vec(hi - lo)} m, robot frame, z up\n")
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
        gripper = gripper if isinstance(gripper, str) else "+".join(gripper)  # clutter mode's default pair
        if grasps is None:
            print(f"{name:<9} {gripper:<8} {'-':>6} {'-':>8}  unavailable: {dt}")
        elif len(grasps):
            best = grasps[0]
            print(f"{name:<9} {gripper:<8} {len(grasps):>6} {dt * 1e3:>8.1f}  {fmt_vec(best.position):<26} "
                  f"{fmt_vec(best.approach):<26} {best.score:>8.4f}")
        else:
            print(f"{name:<9} {gripper:<8} {0:>6} {dt * 1e3:>8.1f}  no grasp: {grasps.reason}")
    return 0


def _registries() -> str:
    """The registered methods and grippers, for ``--help`` (no planner is imported)."""
    from .planners import planner_names
    from .grippers import GRIPPERS
    from .planners import DEFAULT_GRIPPER

    methods = ", ".join(f"{m} ({DEFAULT_GRIPPER[m]})" if m in DEFAULT_GRIPPER else m for m in planner_names())
    return f"methods (default gripper): {methods}\ngrippers: {', '.join(GRIPPERS)}"


def _wanted(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line (the first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``graspkit`` parser; of the feature subcommands only the one in ``argv`` is loaded.

    With ``argv=None`` every feature subcommand is loaded (a complete parser, e.g. for docs).
    """
    registries = _registries()
    parser = argparse.ArgumentParser(prog="graspkit", description="Robot grasps from 3D point clouds.",
                                     epilog=registries, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("info", help="describe a point-cloud file")
    p.add_argument("file")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("plan", help="plan grasps on a point-cloud file", epilog=registries,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file")
    p.add_argument("--method", default="cna", help="a registered method (listed below)")
    p.add_argument("--gripper", default=None, help="a gripper name (default: per method, listed below)")
    p.add_argument("--up", type=float, nargs=3, default=(0.0, 0.0, 1.0), metavar=("X", "Y", "Z"),
                   help="direction against gravity in the cloud frame")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--top", type=int, default=10, help="how many grasps to print")
    p.add_argument("--json", action="store_true", help="print grasps as JSON")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help=f"write the planner's figure ({', '.join(FIGURES)})")
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="planner parameter")
    importlib.import_module("graspkit.viz.cli").add_plan_arguments(p)  # ros: bag and output options
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser("demo", help="plan grasps on a bundled real cloud with every planner")
    p.set_defaults(func=_cmd_demo)

    wanted = None if argv is None else _wanted(argv)
    for name, (module_name, help_text) in COMMANDS.items():
        if name in sub.choices:  # registered along with an earlier command of the same module
            continue
        if argv is None or name == wanted:
            importlib.import_module(module_name).register(sub)
        else:
            sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``graspkit`` command on ``argv`` (default: ``sys.argv[1:]``); the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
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
