"""``graspkit train haf|agile|selector``: regenerate the shipped learned models from a seed.

Each command writes the model files (``.npz``) and their ``.json`` sidecars, whose ``command``
field is the command line that rebuilds them.  ``--workers N`` / ``--scheduler ADDRESS`` render and
label the scenes on local processes or a Dask cluster (one seeded task per scene: the files are
the same as on one process); ``--resume`` continues an interrupted AGILE or selector run.

References
----------
Thesis sections 3.1.1 (HAF), 3.1.2 (AGILE), 4.1.4 and 6.2 (a learned planner selector).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from .._cli_util import package_data_dir, progress_printer

__all__ = ["register"]


def _cmd_train_haf(args: argparse.Namespace) -> int:
    from .haf import train_haf

    out = Path(args.out) if args.out else package_data_dir()
    clf: dict[str, Any] = {}
    if args.kernels:
        clf["kernels"] = tuple(args.kernels)
    report = train_haf(out, seed=args.seed, n_scenes=args.scenes, labels=args.labels,
                       grippers=tuple(args.grippers), pool_size=args.pool, n_select=args.select,
                       max_windows=args.max_windows, neg_per_cloud=args.neg_per_cloud, classifier=clf or None,
                       seeding=args.seeding, workers=args.workers, scheduler=args.scheduler, progress=progress_printer())
    for name, m in report["models"].items():
        v, t = m["validation"], m["test"]
        print(f"{name:8s} {m['config']}  validation acc {v['accuracy']:.3f} prec {v['precision']:.3f} "
              f"rec {v['recall']:.3f} | test acc {t['accuracy']:.3f} prec {t['precision']:.3f} rec {t['recall']:.3f}"
              + (f" | best grasp succeeds on {m['test_detection']['top1_success']:.0%} of test clouds"
                 if "test_detection" in m else ""))
    print(f"files written to {out} in {report['timing']['total_s']:.0f} s")
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=2, default=str) + "\n")
    return 0


def _cmd_train_agile(args: argparse.Namespace) -> int:
    from .agile import train_agile

    out = Path(args.out) if args.out else package_data_dir()
    journal = None if args.seeding == "sequential" else out / "agile_tasks.jsonl"
    report = train_agile(out, seed=args.seed, n_scenes=args.scenes, grippers=tuple(args.grippers),
                         num_samples=args.samples, max_per_scene=args.per_scene, seeding=args.seeding,
                         workers=args.workers, scheduler=args.scheduler, journal=journal, resume=args.resume,
                         progress=progress_printer())
    if journal is not None:
        journal.unlink(missing_ok=True)  # the models are written: nothing left to resume
    for name, m in report["models"].items():
        v = m["validation"]
        print(f"{name:8s} C={m['classifier']['C']:<6} hands {m['counts']['hands']:6d}  validation "
              f"acc {v['accuracy']:.3f} prec {v['precision']:.3f} rec {v['recall']:.3f}")
    print(f"files written to {out} in {report['total_s']:.0f} s")
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=2, default=str) + "\n")
    return 0


def _cmd_train_selector(args: argparse.Namespace) -> int:
    from ..strategy.selector import default_selector_path
    from .selector import train_selector

    say = progress_printer()
    out = args.out or default_selector_path()
    items = args.items.split(",") if args.items else None
    journal = Path(out).with_name(Path(out).stem + "_tasks.jsonl")
    side = train_selector(out, seed=args.seed, attempts=args.attempts, items=items, C=args.C,
                          data_path=args.data, from_data=args.from_data, workers=args.workers,
                          scheduler=args.scheduler, journal=journal, resume=args.resume, progress=say)
    journal.unlink(missing_ok=True)  # the model is written: nothing left to resume
    ev = side["held_out_items_evaluation"]
    print(f"selector written to {out}")
    print(f"held-out items, first-choice success: selector {ev['selector_first_choice']:.1%}, "
          f"Table 4.7 {ev['table_4_7_first_choice']:.1%}, always CNA+vacuum {ev['always_cna_vacuum']:.1%}, "
          f"oracle {ev['oracle_any_strategy']:.1%} ({ev['graspable_segments']} segments)")
    return 0


def _add_executor(p: argparse.ArgumentParser, *, seeding: bool, resume: str | None) -> None:
    p.add_argument("--workers", type=int, default=1,
                   help="local worker processes for the scenes (default 1: this process); with --scheduler local, "
                        "the cluster size.  The files are the same for every choice")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the scenes on a Dask cluster: tcp://host:8786, or 'local' (needs graspkit[distributed])")
    if seeding:
        p.add_argument("--seeding", choices=("tasks", "sequential"), default="tasks",
                       help="tasks: every scene has its own seed (any --workers / --scheduler, same files); "
                            "sequential: all scenes draw from one generator in this process (how the files "
                            "shipped before scenes were tasks were made)")
    if resume:
        p.add_argument("--resume", action="store_true",
                       help=f"continue an interrupted run from its journal ({resume}, removed once the files "
                            f"are written): only the missing scenes are rendered")


def _add_haf(train_sub: Any) -> None:
    p = train_sub.add_parser("haf", help="regenerate the HAF feature set and SVMs (graspkit/data)",
                             description="Collect labelled windows, select HAF features by F-score, fit "
                                         "and validate one SVM per gripper, write .npz + .json sidecars.")
    p.add_argument("--seed", type=int, default=0, help="seed of scenes, pool, selection and splits")
    p.add_argument("--out", default=None, help="output folder (default: the package's data folder)")
    p.add_argument("--scenes", type=int, default=150, help="scenes (one HAF input cloud each)")
    p.add_argument("--labels", choices=("outcome", "geometric"), default="outcome",
                   help="outcome model on rendered scenes, or the geometric test on synthetic scenes")
    p.add_argument("--grippers", nargs="+", default=["pincher", "wide"])
    p.add_argument("--pool", type=int, default=70000, help="candidate features generated")
    p.add_argument("--select", type=int, default=300, help="features kept")
    p.add_argument("--max-windows", type=int, default=6000, help="training windows per gripper")
    p.add_argument("--neg-per-cloud", type=int, default=500, help="negative windows kept per cloud")
    p.add_argument("--kernels", nargs="+", choices=("linear", "rbf"), default=None)
    p.add_argument("--report", default=None, metavar="JSON", help="also write the full report here")
    _add_executor(p, seeding=True, resume=None)
    p.set_defaults(func=_cmd_train_haf)


def _add_agile(train_sub: Any) -> None:
    p = train_sub.add_parser(
        "agile", help="regenerate the AGILE SVMs (graspkit/data)",
        description="Render tote scenes, search hands, label them antipodal, fit and validate one linear "
                    "SVM on HOG descriptors per gripper, write .npz + .json sidecars.")
    p.add_argument("--seed", type=int, default=0, help="seed of scenes, samples and the split")
    p.add_argument("--out", default=None, help="output folder (default: the package's data folder)")
    p.add_argument("--scenes", type=int, default=150, help="rendered scenes per gripper")
    p.add_argument("--samples", type=int, default=500, help="samples per scene")
    p.add_argument("--per-scene", type=int, default=150, help="hands kept per scene (balanced)")
    p.add_argument("--grippers", nargs="+", default=["pincher", "agile"])
    p.add_argument("--report", default=None, metavar="JSON", help="also write the full report here")
    _add_executor(p, seeding=True, resume="OUT/agile_tasks.jsonl")
    p.set_defaults(func=_cmd_train_agile)


def _add_selector(train_sub: Any) -> None:
    p = train_sub.add_parser(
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
    _add_executor(p, seeding=False, resume="<out>_tasks.jsonl beside the output")
    p.set_defaults(func=_cmd_train_selector)


def register(subparsers: Any) -> None:
    """Add ``train`` with its ``haf``, ``agile`` and ``selector`` subcommands."""
    train = subparsers.add_parser("train", help="train the learned models shipped with graspkit")
    train.set_defaults(func=lambda a: train.print_help() or 0)
    sub = train.add_subparsers(dest="train_command")
    _add_haf(sub)
    _add_agile(sub)
    _add_selector(sub)
