"""AGILE against GPD, in one run: GPD's whole ``detect_grasps`` process beside graspkit's AGILE.

For each of the six AGILE benchmark clouds (those of ``benchmarks/bench_agile.py``):

1. the cloud is handed to GPD as it is if it is a PCD file PCL reads (``VERSION`` line, ``x y z``
   fields first), otherwise it is written as a binary PCD of its points;
2. a GPD config is written per sample count: upstream's ``cfg/eigen_params.cfg`` with
   ``num_samples`` set, every ``plot_*`` off and absolute paths to the hand and image geometry
   and to the LeNet weights (all other keys stay upstream's, e.g. ``num_threads = 4``);
3. GPD's whole process is timed (wall clock from start to exit: loading, voxel grid, normals,
   hand search, images, CNN; median of ``--gpd-runs``, default 3) and graspkit's
   ``plan_grasps(cloud, method="agile", num_samples=2000, rng=0)`` in this process, warm (median of
   ``--agile-runs``, default 5).  The runs of both alternate, so they see the same load.

``uptime`` is recorded before and after.  The result is a markdown table on stdout and, with
``--out``, a JSON file with every time.  GPD is not built in CI: without its binary the script
stops with a message saying how to build it (``docs/performance.md``, "AGILE against GPD").

Run::

    python benchmarks/gpd_compare.py --gpd /work/gpd_build/detect_grasps --samples 30 2000 --out gpd.json

GPD's public snapshot lacks the LeNet's ``ip1_weights.bin``; the build in the docs writes it as
zeros of the right size.  The script reports when the weights are such a stand-in: GPD's times
then hold (the network does the same arithmetic), its scores do not.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import graspkit
from graspkit.agile import run_agile

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "clouds"
BUILD_HELP = "build it as in docs/performance.md, section 'AGILE against GPD'"

#: name -> (file under tests/data/clouds, graspkit gripper); the clouds of bench_agile.py.
CLOUDS: dict[str, tuple[str, str]] = {
    "krylon": ("gpd/krylon.pcd", "agile"),
    "pcd1": ("haf/pcd1.pcd", "pincher"),
    "pcd2": ("haf/pcd2.pcd", "pincher"),
    "pcd11": ("haf/pcd11.pcd", "pincher"),
    "plastic_mug2": ("haf/plastic_mug2.pcd", "pincher"),
    "table1_mult_obj": ("haf/table1_mult_obj_rcs_1428580506606673.pcd", "pincher"),
}

#: The float32 count of each parameter file of GPD's 15-channel Eigen LeNet:
#: conv 5x5 15->20, conv 5x5 20->50, dense 50*12*12 -> 500, dense 500 -> 2.
LENET_FLOATS: dict[str, int] = {
    "conv1_weights.bin": 5 * 5 * 15 * 20, "conv1_biases.bin": 20,
    "conv2_weights.bin": 5 * 5 * 20 * 50, "conv2_biases.bin": 50,
    "ip1_weights.bin": 50 * 12 * 12 * 500, "ip1_biases.bin": 500,
    "ip2_weights.bin": 500 * 2, "ip2_biases.bin": 2,
}

#: What the script reads from GPD's stdout.
GPD_PATTERNS: dict[str, re.Pattern[str]] = {
    "points": re.compile(r"Processing cloud with (\d+) points"),
    "hand_sets": re.compile(r"Generated (\d+) hand sets"),
    "classified": re.compile(r"Created (\d+) images"),
    "returned": re.compile(r"Selected the (\d+) best grasps"),
    "self_total_s": re.compile(r"TOTAL: ([0-9.]+)s"),
}


# ----------------------------------------------------------------------------------------------
# GPD set-up
# ----------------------------------------------------------------------------------------------
def check_binary(path: Path) -> Path:
    """``path`` resolved if it is an executable file; else exit with how to build GPD."""
    if not path.is_file():
        sys.exit(f"GPD's detect_grasps not found at {path}: GPD is not built here; {BUILD_HELP}, "
                 "then pass its path with --gpd")
    if not os.access(path, os.X_OK):
        sys.exit(f"{path} is not executable; {BUILD_HELP}")
    return path.resolve()


def source_dir(binary: Path, given: Path | None) -> Path:
    """GPD's source tree: ``given``, or the one recorded in the build's ``CMakeCache.txt``."""
    if given is None:
        cache = binary.parent / "CMakeCache.txt"
        if not cache.is_file():
            sys.exit(f"no CMakeCache.txt beside {binary}; pass GPD's source tree with --gpd-source")
        m = re.search(r"^CMAKE_HOME_DIRECTORY:INTERNAL=(.+)$", cache.read_text(), flags=re.M)
        if m is None:
            sys.exit(f"{cache} names no source directory; pass GPD's source tree with --gpd-source")
        given = Path(m.group(1).strip())
    cfg = given / "cfg" / "eigen_params.cfg"
    if not cfg.is_file():
        sys.exit(f"{cfg} not found: --gpd-source must be GPD's source tree (with cfg/eigen_params.cfg)")
    return given


def check_weights(weights: Path) -> str:
    """``"upstream"`` or ``"stand-in (zeros)"``; exits if a LeNet file is missing or has the wrong size."""
    zeros = []
    for name, n in LENET_FLOATS.items():
        f = weights / name
        if not f.is_file():
            sys.exit(f"GPD's network parameter {f} is missing; {BUILD_HELP} (it writes a stand-in)")
        if f.stat().st_size != 4 * n:
            sys.exit(f"{f} has {f.stat().st_size} bytes, the 15-channel LeNet needs {4 * n}")
        if not np.any(np.fromfile(f, dtype=np.float32)):
            zeros.append(name)
    return f"stand-in (zeros): {', '.join(zeros)}" if zeros else "upstream"


def write_config(src: Path, weights: Path, num_samples: int, out: Path) -> Path:
    """Upstream's ``eigen_params.cfg`` with ``num_samples``, plots off and absolute paths, at ``out``."""
    override = {
        "num_samples": str(num_samples),
        "hand_geometry_filename": str(src / "cfg" / "hand_geometry.cfg"),
        "image_geometry_filename": str(src / "cfg" / "image_geometry_15channels.cfg"),
        "weights_file": str(weights) + os.sep,  # GPD appends the file names to this string
    }
    lines, seen = [f"# written by benchmarks/gpd_compare.py from {src / 'cfg' / 'eigen_params.cfg'}"], set()
    for line in (src / "cfg" / "eigen_params.cfg").read_text().splitlines():
        key = line.split("=", 1)[0].strip() if "=" in line and not line.lstrip().startswith("#") else None
        if key in override:
            line = f"{key} = {override[key]}"
            seen.add(key)
        elif key is not None and key.startswith("plot_"):
            line = f"{key} = 0"
        lines.append(line)
    missing = set(override) - seen
    if missing:
        sys.exit(f"upstream's eigen_params.cfg has no {sorted(missing)}; this script expects GPD 2.0's config keys")
    out.write_text("\n".join(lines) + "\n")
    return out


def gpd_input(path: Path, cloud: graspkit.Cloud, workdir: Path) -> Path:
    """``path`` if PCL reads it as it is, else a binary PCD of ``cloud``'s points in ``workdir``."""
    if path.suffix.lower() == ".pcd":
        with open(path, "rb") as fh:
            head = fh.read(4096).decode("ascii", errors="replace").splitlines()
        fields = next((ln.split()[1:] for ln in head if ln.startswith("FIELDS")), [])
        if any(ln.startswith("VERSION") for ln in head) and fields[:3] == ["x", "y", "z"]:
            return path
    return graspkit.write_cloud(workdir / f"{path.stem}.pcd", np.asarray(cloud.points, dtype=np.float64))


def run_gpd(binary: Path, cfg: Path, pcd: Path, workdir: Path, timeout: float) -> dict[str, Any]:
    """Wall seconds of one whole ``detect_grasps`` process and what it printed; exits if it fails."""
    t0 = time.perf_counter()
    try:
        p = subprocess.run([str(binary), str(cfg), str(pcd)], cwd=workdir, capture_output=True,
                           text=True, errors="replace", timeout=timeout)
    except subprocess.TimeoutExpired:
        sys.exit(f"detect_grasps took more than {timeout:.0f} s on {pcd} with {cfg}")
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"detect_grasps failed on {pcd} (exit code {p.returncode}):\n{p.stdout[-1500:]}\n{p.stderr[-1500:]}")
    out: dict[str, Any] = {"wall_s": wall}
    for key, pat in GPD_PATTERNS.items():
        m = pat.search(p.stdout)
        out[key] = (float(m.group(1)) if key.endswith("_s") else int(m.group(1))) if m else None
    if out["returned"] is None:  # GPD returns early, silently, when no hand set is found
        out["returned"] = 0
    return out


# ----------------------------------------------------------------------------------------------
# graspkit side
# ----------------------------------------------------------------------------------------------
def agile_counts(cloud: graspkit.Cloud, gripper: str, num_samples: int) -> dict[str, int]:
    """Hands found, classified (described + SVM) and returned by AGILE at ``rng=0`` (untimed)."""
    res = run_agile(cloud, gripper=gripper, rng=0, num_samples=num_samples)
    return {"found": int(len(res.svm_value)), "classified": int(np.isfinite(res.svm_value).sum()),
            "returned": int(len(res.grasps))}


def time_agile(cloud: graspkit.Cloud, gripper: str, num_samples: int) -> tuple[float, int]:
    """Wall seconds of one ``plan_grasps`` AGILE call and the number of grasps it returned."""
    t0 = time.perf_counter()
    g = graspkit.plan_grasps(cloud, method="agile", gripper=gripper, rng=0, num_samples=num_samples)
    return time.perf_counter() - t0, len(g)


# ----------------------------------------------------------------------------------------------
# the run
# ----------------------------------------------------------------------------------------------
def uptime() -> str:
    """The output of ``uptime`` (the load averages from ``os.getloadavg`` if it is absent)."""
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "load average: " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def compare(name: str, args: argparse.Namespace, binary: Path, cfgs: dict[int, Path], workdir: Path) -> dict[str, Any]:
    """Interleaved GPD and AGILE runs on one cloud."""
    rel, gripper = CLOUDS[name]
    path = DATA / rel
    cloud = graspkit.read_cloud(path)
    pcd = gpd_input(path, cloud, workdir)
    counts = agile_counts(cloud, gripper, args.agile_samples)  # also the warm-up
    time_agile(cloud, gripper, args.agile_samples)  # warm-up of the timed call itself
    gpd_runs: dict[int, list[dict[str, Any]]] = {n: [] for n in cfgs}
    agile_s: list[float] = []
    for r in range(max(args.gpd_runs, args.agile_runs)):
        if r < args.agile_runs:
            dt, n_ret = time_agile(cloud, gripper, args.agile_samples)
            agile_s.append(dt)
            if n_ret != counts["returned"]:
                sys.exit(f"AGILE returned {n_ret} grasps on {name}, the counting run {counts['returned']}: not seeded?")
        if r < args.gpd_runs:
            for n, cfg in cfgs.items():
                gpd_runs[n].append(run_gpd(binary, cfg, pcd, workdir, args.timeout))
    gpd = {}
    for n, runs in gpd_runs.items():
        walls = [x["wall_s"] for x in runs]
        gpd[str(n)] = {"median_s": statistics.median(walls), "runs_s": walls,
                       **{k: runs[-1][k] for k in GPD_PATTERNS if k != "self_total_s"},
                       "self_total_s": statistics.median(x["self_total_s"] or float("nan") for x in runs)}
    return {"file": rel, "gpd_input": str(pcd), "points": len(cloud), "gripper": gripper,
            "agile": {"samples": args.agile_samples, "median_s": statistics.median(agile_s),
                      "runs_s": agile_s, **counts},
            "gpd": gpd}


def table(results: dict[str, dict[str, Any]], samples: list[int], agile_samples: int) -> str:
    """The markdown table of a run."""
    head = ["cloud", "points", *[f"GPD {n} samples (s)" for n in samples], f"graspkit {agile_samples} (s)",
            *[f"graspkit / GPD {n}" for n in samples], "graspkit hands classified / returned",
            *[f"GPD {n}: classified / returned" for n in samples]]
    rows = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for name, r in results.items():
        a = r["agile"]
        cells = [f"`{name}`", f"{r['points']:,}", *[f"{r['gpd'][str(n)]['median_s']:.2f}" for n in samples],
                 f"{a['median_s']:.2f}", *[f"{a['median_s'] / r['gpd'][str(n)]['median_s']:.2f}" for n in samples],
                 f"{a['classified']:,} / {a['returned']}",
                 *[f"{r['gpd'][str(n)]['classified'] or 0:,} / {r['gpd'][str(n)]['returned']}" for n in samples]]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gpd", type=Path, default=Path(os.environ.get("GPD_BIN", "/work/gpd_build/detect_grasps")),
                    help="GPD's detect_grasps binary (default $GPD_BIN or /work/gpd_build/detect_grasps)")
    ap.add_argument("--gpd-source", type=Path, default=None,
                    help="GPD's source tree (default: the one in the build's CMakeCache.txt)")
    ap.add_argument("--weights", type=Path, default=None,
                    help="directory of the 15-channel LeNet parameters (default <source>/models/lenet/15channels/params)")
    ap.add_argument("--samples", type=int, nargs="+", default=[30, 2000], help="GPD's num_samples, one column each")
    ap.add_argument("--agile-samples", type=int, default=2000, help="graspkit AGILE's num_samples")
    ap.add_argument("--gpd-runs", type=int, default=3, help="timed GPD processes per cloud and sample count")
    ap.add_argument("--agile-runs", type=int, default=5, help="timed AGILE calls per cloud")
    ap.add_argument("--clouds", nargs="+", choices=list(CLOUDS), default=list(CLOUDS))
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds before a GPD process counts as failed")
    ap.add_argument("--out", type=Path, default=None, help="JSON file for every time and count")
    args = ap.parse_args(argv)
    if min(args.samples + [args.agile_samples, args.gpd_runs, args.agile_runs]) < 1:
        ap.error("--samples, --agile-samples, --gpd-runs and --agile-runs must be at least 1")

    binary = check_binary(args.gpd)
    src = source_dir(binary, args.gpd_source)
    weights = (args.weights or src / "models" / "lenet" / "15channels" / "params").resolve()
    weights_kind = check_weights(weights)
    before, t_start = uptime(), time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gpd_compare_") as tmp:
        workdir = Path(tmp)
        cfgs = {n: write_config(src, weights, n, workdir / f"gpd_{n}_samples.cfg") for n in args.samples}
        first = DATA / CLOUDS[args.clouds[0]][0]  # one untimed process pages GPD's libraries in
        run_gpd(binary, cfgs[min(cfgs)], gpd_input(first, graspkit.read_cloud(first), workdir), workdir, args.timeout)
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True).stdout.strip()
        results: dict[str, Any] = {}
        report = {"uptime_before": before, "uptime_after": None, "elapsed_s": None,
                  "graspkit_commit": commit, "gpd_binary": str(binary), "gpd_source": str(src),
                  "gpd_weights": str(weights), "gpd_weights_kind": weights_kind,
                  "gpd_config": cfgs[min(cfgs)].read_text(), "gpd_runs": args.gpd_runs,
                  "agile_runs": args.agile_runs, "cpus": os.cpu_count(), "python": platform.python_version(),
                  "numpy": np.__version__, "clouds": results}
        for name in args.clouds:
            results[name] = compare(name, args, binary, cfgs, workdir)
            print(f"# {name}: done after {time.perf_counter() - t_start:.0f} s", file=sys.stderr, flush=True)
            if args.out is not None:  # after every cloud, so a long run that is stopped keeps its clouds
                args.out.write_text(json.dumps(report, indent=1) + "\n")
    after = uptime()
    report.update(uptime_after=after, elapsed_s=time.perf_counter() - t_start)
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=1) + "\n")
    print(f"GPD {binary} (weights: {weights_kind}), medians of {args.gpd_runs} whole processes; graspkit "
          f"{commit} AGILE in-process, warm, medians of {args.agile_runs}; interleaved per cloud.")
    print(f"uptime before: {before}\nuptime after:  {after}\n")
    print(table(results, args.samples, args.agile_samples))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
