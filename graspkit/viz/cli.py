"""Command-line side of bags, scene export and the viewer.

    graspkit info scene.bag                                   # cloud topics, counts, frame_ids
    graspkit plan scene.bag --topic /camera/depth/points --index 3
    graspkit plan scene.bag --topic /camera/depth/points --all --out grasps.jsonl --bag-out grasps.mcap
    graspkit plan object.pcd --export scene.glb
    graspkit view scene.mcap --method cna --gripper vacuum --port 8080

``graspkit.cli`` calls :func:`add_plan_arguments`, :func:`wants_plan` / :func:`cmd_plan` and
:func:`cmd_info_bag`; :func:`register` adds ``view``.  See docs/ros.md and docs/viewer.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import GraspkitError

__all__ = ["register", "add_plan_arguments", "wants_plan", "cmd_plan", "is_bag_path", "cmd_info_bag"]

_TOTES = ("tote", "bin")


def is_bag_path(path: str) -> bool:
    """True if ``path`` is read as a ROS bag."""
    from ..cloud._bag import is_bag

    return is_bag(path)


def cmd_info_bag(args: argparse.Namespace) -> int:
    """``graspkit info BAG``: one line per PointCloud2 topic."""
    from ..cloud._bag import bag_topics

    rows = bag_topics(args.file)
    print(f"bag:        {args.file}")
    if not rows:
        print("no sensor_msgs/PointCloud2 topic")
        return 0
    print(f"{'topic':<32} {'messages':>8}  {'frame_id':<20} {'width x height':>14}")
    for r in rows:
        print(f"{r['topic']:<32} {r['count']:>8}  {','.join(r['frame_ids']):<20} {r['width']:>6} x {r['height']:<6}")
    return 0


def add_plan_arguments(p: argparse.ArgumentParser) -> None:
    """The bag, output and export options of ``graspkit plan``."""
    p.add_argument("--topic", default=None, help="bag: the PointCloud2 topic (default: the only one)")
    p.add_argument("--index", type=int, default=0, help="bag: which message of the topic (from 0)")
    p.add_argument("--all", action="store_true", help="bag: plan on every message of the topic")
    p.add_argument("--out", default=None, metavar="JSONL", help="write one JSON line of grasps per cloud")
    p.add_argument("--bag-out", default=None, metavar="BAG",
                   help="write the grasps as geometry_msgs/PoseArray (.mcap, .db3, .bag or a folder)")
    p.add_argument("--grasp-topic", default="/graspkit/grasps", help="topic of the --bag-out PoseArrays")
    p.add_argument("--export", default=None, metavar="GLB|PLY", help="write the cloud and the top grasps as meshes")
    p.add_argument("--tote", choices=_TOTES, default=None, help="--export: draw the ARC'17 tote or bin at the origin")


def wants_plan(args: argparse.Namespace) -> bool:
    """True when ``graspkit plan`` needs this module (a bag, or a bag/export option)."""
    return bool(is_bag_path(args.file) or args.topic or args.index or args.all or args.out or args.bag_out or args.export)


def _plan(cloud: Any, args: argparse.Namespace, params: dict[str, Any]) -> Any:
    from ..planners import plan_grasps

    return plan_grasps(cloud, method=args.method, gripper=args.gripper, rng=args.seed, up=args.up, **params)


def _json_line(cloud: Any, grasps: Any) -> str:
    rec = {"topic": getattr(cloud, "topic", ""), "index": getattr(cloud, "index", 0),
           "frame_id": getattr(cloud, "frame_id", ""), "stamp_ns": getattr(cloud, "stamp_ns", 0)}
    rec.update(grasps.to_dict())
    return json.dumps(rec)


def cmd_plan(args: argparse.Namespace) -> int:
    """``graspkit plan`` on a bag message, on every message (``--all``), with outputs."""
    from .._cli_util import grasp_table, parse_params
    from ..cloud.io import read_cloud

    params = parse_params(args.param)
    bag = is_bag_path(args.file)
    if (args.topic or args.index or args.all) and not bag:
        raise GraspkitError(f"--topic, --index and --all apply to ROS bags; {args.file} is not one")
    if args.all and args.export:
        raise GraspkitError("--export writes one scene: use it with --index, not --all")
    if args.bag_out and Path(args.bag_out).exists():
        raise GraspkitError(f"--bag-out {args.bag_out} exists already; give a new path")
    out = open(args.out, "w", encoding="utf-8") if args.out else None  # noqa: SIM115 (closed below)
    poses: list[tuple[str, int, Any]] = []
    try:
        if args.all:
            from tqdm import tqdm

            from ..cloud._bag import bag_topics, iter_bag_clouds

            counts = {r["topic"]: r["count"] for r in bag_topics(args.file)}
            total = counts.get(args.topic) if args.topic else (next(iter(counts.values())) if len(counts) == 1 else None)
            n_grasps = n_clouds = 0
            t0 = time.perf_counter()
            for cloud in tqdm(iter_bag_clouds(args.file, args.topic), total=total, unit="cloud", file=sys.stderr):
                grasps = _plan(cloud, args, params)
                n_clouds, n_grasps = n_clouds + 1, n_grasps + len(grasps)
                if out:
                    out.write(_json_line(cloud, grasps) + "\n")
                poses.append((args.grasp_topic, cloud.log_time_ns, grasps.to_pose_array()))
            print(f"{n_clouds} cloud(s), {n_grasps} grasp(s) with {args.method} in {time.perf_counter() - t0:.1f} s")
        else:
            cloud = read_cloud(args.file, args.topic, args.index) if bag else read_cloud(args.file)
            t0 = time.perf_counter()
            grasps = _plan(cloud, args, params)
            dt = time.perf_counter() - t0
            if out:
                out.write(_json_line(cloud, grasps) + "\n")
            poses.append((args.grasp_topic, getattr(cloud, "log_time_ns", 0), grasps.to_pose_array()))
            if args.json:
                print(grasps.top(args.top).to_json(indent=2))
            else:
                where = f" on {cloud.topic}[{cloud.index}] (frame {cloud.frame_id!r})" if bag else ""
                print(f"{grasps.method} / {grasps.gripper}: {len(grasps)} grasp(s){where} in {dt * 1e3:.1f} ms")
                print(grasp_table(grasps, top=args.top))
            if args.export:
                _export(args, cloud, grasps)
    finally:
        if out:
            out.close()
    if args.out:
        print(f"grasps written to {args.out}")
    if args.bag_out:
        from ..cloud._bag_write import write_bag

        write_bag(args.bag_out, poses)
        print(f"{len(poses)} PoseArray message(s) on {args.grasp_topic} written to {args.bag_out}")
    return 0


def _export(args: argparse.Namespace, cloud: Any, grasps: Any) -> None:
    from .export import export_scene

    tote = None
    if args.tote:
        from ..scene.tote import ARC_BIN, ARC_TOTE

        tote = ARC_TOTE if args.tote == "tote" else ARC_BIN
    export_scene(args.export, cloud, grasps, top=args.top, tote=tote)
    print(f"scene written to {args.export}")


def _cmd_view(args: argparse.Namespace) -> int:
    from ..cloud.io import read_cloud
    from .viewer import GraspViewer

    cloud = read_cloud(args.file, args.topic, args.index) if is_bag_path(args.file) else read_cloud(args.file)
    viewer = GraspViewer(cloud, method=args.method, gripper=args.gripper, up=args.up, top=args.top,
                         max_points=args.max_points, rng=args.seed).start(port=args.port, host=args.host)
    print(f"graspkit viewer on {viewer.url}  ({viewer.points_shown} points, {len(viewer.grasps)} grasps; Ctrl-C stops)")
    sys.stdout.flush()
    try:
        if args.serve_seconds is None:
            while True:
                time.sleep(3600)
        time.sleep(max(args.serve_seconds, 0.0))
    except KeyboardInterrupt:
        pass
    finally:
        viewer.stop()
    return 0


def register(subparsers: Any) -> None:
    """Add ``graspkit view``."""
    p = subparsers.add_parser("view", help="serve a 3D view of a cloud and its grasps on localhost (viser)")
    p.add_argument("file", help="a point-cloud file or a ROS bag")
    p.add_argument("--method", default="cna", help="planner (cna, haf, agile, centroid)")
    p.add_argument("--gripper", default=None, help="vacuum, pincher, wide, agile (default: per method)")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--host", default="127.0.0.1", help="interface to serve on (127.0.0.1: this machine only)")
    p.add_argument("--topic", default=None, help="bag: the PointCloud2 topic")
    p.add_argument("--index", type=int, default=0, help="bag: which message")
    p.add_argument("--up", type=float, nargs=3, default=(0.0, 0.0, 1.0), metavar=("X", "Y", "Z"))
    p.add_argument("--top", type=int, default=10, help="grasps drawn at first")
    p.add_argument("--max-points", type=int, default=500_000, help="subsample larger clouds to this many points")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--serve-seconds", type=float, default=None, help="stop after this many seconds (default: never)")
    p.set_defaults(func=_cmd_view)
