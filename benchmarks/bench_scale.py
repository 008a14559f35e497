"""Benchmark: a 5M-point frame through ``read_cloud``, the voxel grid and CNA, with peak memory.

A tote-like scene is generated once into a temporary folder as a binary PCD (x y z float32,
5,000,000 points, 60 MB): the floor and the four inner walls of a 60 x 40 x 25 cm tote, and a
15 x 10 x 8 cm box lying on the floor, sampled in proportion to their areas (about 0.4 mm apart)
with 1 mm of sensor noise.  A fresh Python process then

1. reads the file (``read_cloud``),
2. downsamples the whole frame (``voxel_grid``, 5 mm),
3. crops the item (``crop_box`` above the floor, inside the walls) and plans on it with CNA
   (``plan_grasps(..., "cna", "vacuum")``, which voxel-grids the item itself),

timing each stage and reading the process's peak resident set size after each one
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``: the high-water mark since the process started,
the interpreter and imports included).  Goal: at most 4 GB peak.

Run with ``python benchmarks/bench_scale.py`` (``--points N`` for another size, ``--json`` for
machine-readable output), or ``pytest benchmarks/bench_scale.py``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path



N_POINTS = 5_000_000
LEAF = 0.005
PEAK_GOAL_GB = 4.0
TOTE = (0.60, 0.40, 0.25)  # inner length, width, height (m); floor at z = 0, centred on x = y = 0
BOX = (0.15, 0.10, 0.08)  # the item, lying on the floor at the centre

_CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()

import graspkit
from graspkit.cloud.io import read_cloud
from graspkit.cloud.filters import crop_box, voxel_grid

def peak_mb():
    # VmHWM: this process's own high-water mark (ru_maxrss also counts the parent's, inherited
    # through fork and exec); ru_maxrss where /proc is missing
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

out = {"import_s": time.perf_counter() - t0, "import_peak_mb": peak_mb()}
path, leaf, lx, ly = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
t = time.perf_counter(); cloud = read_cloud(path)
out.update(read_s=time.perf_counter() - t, read_peak_mb=peak_mb(), points=len(cloud))
t = time.perf_counter(); vox = voxel_grid(cloud, leaf)
out.update(voxel_s=time.perf_counter() - t, voxel_peak_mb=peak_mb(), voxels=len(vox.points))
del vox
t = time.perf_counter()
inside = crop_box(cloud, (-lx / 2 + 0.01, -ly / 2 + 0.01, 0.01), (lx / 2 - 0.01, ly / 2 - 0.01, 1.0))
item = cloud.points[inside]
grasps = graspkit.plan_grasps(item, "cna", "vacuum", rng=0, up=(0.0, 0.0, 1.0))
out.update(cna_s=time.perf_counter() - t, cna_peak_mb=peak_mb(), item_points=int(len(item)),
           grasps=len(grasps), best_score=float(grasps[0].score) if len(grasps) else None)
out["total_s"] = out["read_s"] + out["voxel_s"] + out["cna_s"]
out["ru_maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps(out))
"""


def tote_scene(n: int = N_POINTS, seed: int = 0):
    """Points (n, 3) float32 of the tote's floor and inner walls and the box on its floor, metres."""
    import numpy as np

    rng = np.random.default_rng(seed)
    lx, ly, h = TOTE
    bx, by, bz = BOX
    # (area, sampler) of each visible surface; the floor under the box is hidden
    def rect(u0, u1, v0, v1, m, fix_axis, fix_value, axes):
        p = np.empty((m, 3))
        p[:, axes[0]] = rng.uniform(u0, u1, m)
        p[:, axes[1]] = rng.uniform(v0, v1, m)
        p[:, fix_axis] = fix_value
        return p

    surfaces = [
        (lx * ly - bx * by, "floor"),
        (2 * lx * h, "wall_x"),
        (2 * ly * h, "wall_y"),
        (bx * by, "box_top"),
        (2 * bx * bz, "box_x"),
        (2 * by * bz, "box_y"),
    ]
    area = np.array([a for a, _ in surfaces])
    counts = rng.multinomial(n, area / area.sum())
    parts = []
    for (_, name), m in zip(surfaces, counts):
        if name == "floor":
            p = rect(-lx / 2, lx / 2, -ly / 2, ly / 2, m, 2, 0.0, (0, 1))
            under = (np.abs(p[:, 0]) < bx / 2) & (np.abs(p[:, 1]) < by / 2)
            p[under, 0] = np.sign(p[under, 0]) * rng.uniform(bx / 2, lx / 2, under.sum())  # move them off the box
        elif name == "wall_x":
            p = rect(-lx / 2, lx / 2, 0.0, h, m, 1, 0.0, (0, 2))
            p[:, 1] = np.where(rng.random(m) < 0.5, -ly / 2, ly / 2)
        elif name == "wall_y":
            p = rect(-ly / 2, ly / 2, 0.0, h, m, 0, 0.0, (1, 2))
            p[:, 0] = np.where(rng.random(m) < 0.5, -lx / 2, lx / 2)
        elif name == "box_top":
            p = rect(-bx / 2, bx / 2, -by / 2, by / 2, m, 2, bz, (0, 1))
        elif name == "box_x":
            p = rect(-bx / 2, bx / 2, 0.0, bz, m, 1, 0.0, (0, 2))
            p[:, 1] = np.where(rng.random(m) < 0.5, -by / 2, by / 2)
        else:
            p = rect(-by / 2, by / 2, 0.0, bz, m, 0, 0.0, (1, 2))
            p[:, 0] = np.where(rng.random(m) < 0.5, -bx / 2, bx / 2)
        parts.append(p)
    pts = np.concatenate(parts)
    pts += rng.normal(0.0, 0.001, pts.shape)
    return pts[rng.permutation(len(pts))].astype(np.float32)


def write_scene(folder: Path, n: int = N_POINTS, encoding: str = "binary") -> Path:
    """Write the scene as a binary PCD into ``folder`` (in a subprocess); returns its path.

    The scene is made in another process so that this one stays small: a child inherits its
    parent's ``ru_maxrss`` through fork and exec.
    """
    path = folder / f"tote_{n}_{encoding}.pcd"
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import bench_scale; "
            "from graspkit.cloud.io import write_cloud; "
            "write_cloud(sys.argv[2], bench_scale.tote_scene(int(sys.argv[3])), sys.argv[4])")
    here = str(Path(__file__).resolve().parent)
    subprocess.run([sys.executable, "-c", code, here, str(path), str(n), encoding], check=True)
    return path


def measure(path: Path) -> dict:
    """Run the three stages in a fresh process; returns its timings (s) and peak RSS (MB)."""
    cmd = [sys.executable, "-c", _CHILD, str(path), str(LEAF), str(TOTE[0]), str(TOTE[1])]
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_five_million_points_in_bounded_memory(tmp_path):
    stats = measure(write_scene(tmp_path))
    assert stats["points"] == N_POINTS
    assert stats["grasps"] > 0
    assert max(stats["read_peak_mb"], stats["voxel_peak_mb"], stats["cna_peak_mb"]) < PEAK_GOAL_GB * 1024


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=N_POINTS)
    ap.add_argument("--encoding", default="binary", choices=("binary", "binary_compressed", "ascii"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        stats = measure(write_scene(Path(tmp), args.points, args.encoding))
    if args.json:
        print(json.dumps(stats))
        return 0
    peak = max(stats["read_peak_mb"], stats["voxel_peak_mb"], stats["cna_peak_mb"])
    print(f"{stats['points']:,} points ({args.encoding} PCD); {stats['voxels']:,} voxels at {LEAF * 1e3:g} mm; "
          f"item {stats['item_points']:,} points, {stats['grasps']} grasps")
    for stage in ("import", "read", "voxel", "cna"):
        print(f"  {stage:7s} {stats[stage + '_s']:7.2f} s   peak RSS so far {stats[stage + '_peak_mb']:8.0f} MB")
    print(f"  total   {stats['total_s']:7.2f} s   peak RSS {peak:.0f} MB (goal <= {PEAK_GOAL_GB:g} GB); "
          f"ru_maxrss {stats['ru_maxrss_mb']:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
