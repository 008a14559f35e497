"""A shipped library of Baxter IK solutions over the tote: the first seed :func:`filter_reachable` tries.

Grasps of one plan lie close together, over the same tote.  The nearest stored solution (by tool
pose) usually converges in a few iterations, where the tuck-arms posture and the random library
take twenty and often fail.  The library holds joint configurations only; their tool poses are
computed for the mount in use when the arm first needs them, so any mount can use it (a custom
mount just gets seeds that are farther off).

The file ``graspkit/data/ik_seeds_baxter.npz`` (arrays ``{arm}_{mount}``, ``(N, 7)`` float32, rad)
and its sidecar ``ik_seeds_baxter.json`` are rebuilt by::

    python -m graspkit.robot.seedlib

which solves seeded random grasps around the bundled work cell's tote (positions, heights, rolls
and tilts as in :func:`library_targets`) with the library switched off, and keeps the solutions.

References
----------
Thesis section 3.2.2 (IK of the Baxter arm), 3.2.3 (the tote in front of the robot).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .baxter import ARMS, BaxterArm

__all__ = ["SEEDS_FILE", "stored_solutions", "nearest_stored", "library_targets", "build_library", "main"]

#: The shipped library, inside ``graspkit/data``.
SEEDS_FILE = Path(__file__).resolve().parents[1] / "data" / "ik_seeds_baxter.npz"

#: Configurations kept per (arm, mount).
LIBRARY_SIZE = 2000


def stored_solutions(arm: BaxterArm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stored solutions of the arm's mount kind and their tool poses for its mount.

    Returns ``(qs (N, 7), positions (N, 3), rotations (N, 9))``; empty when the file or the key
    is missing.  Loaded once per arm and kept on it.
    """
    lib = arm.__dict__.get("_stored")
    if lib is None:
        from .ik_batch import chain_fk, chain_of

        key = f"{arm.arm}_{arm.mount.kind}"
        qs = np.zeros((0, 7))
        if SEEDS_FILE.exists():
            with np.load(SEEDS_FILE, allow_pickle=False) as z:
                if key in z.files:
                    qs = np.asarray(z[key], dtype=np.float64)
        qs = np.clip(qs, arm.lower, arm.upper)
        if len(qs):
            _, _, R, pos = chain_fk(chain_of(arm), qs)
            lib = (qs, pos, R.reshape(-1, 9))
        else:
            lib = (qs, np.zeros((0, 3)), np.zeros((0, 9)))
        arm.__dict__["_stored"] = lib
    return lib


def nearest_stored(arm: BaxterArm, targets: np.ndarray) -> np.ndarray | None:
    """``(M, 1, 7)``: the stored solution nearest each target (``(M, 4, 4)``), or None without a library."""
    from .ik_batch import nearest_in

    qs, pos, rot = stored_solutions(arm)
    if not len(qs):
        return None
    return nearest_in(qs, pos, rot, targets, 1)


def library_targets(workcell: Any = None, n: int = 6000, rng: int = 0) -> np.ndarray:
    """``(n, 4, 4)`` seeded random grasp poses in Baxter's base frame around the work cell's tote.

    Positions uniform over the tote's inner floor plus 5 cm on each side, 0 to 30 cm above the
    floor; approaches within 45 degrees of straight down; rolls uniform.
    """
    from ..transforms import pose_from_rt, rot_x, rot_y, rot_z
    from .workcell import load_workcell

    wc = workcell or load_workcell()
    gen = np.random.default_rng(rng)
    sx, sy, _ = wc.tote_inner_size
    local = np.column_stack([(gen.random(n) - 0.5) * (sx + 0.1), (gen.random(n) - 0.5) * (sy + 0.1),
                             gen.random(n) * 0.30])
    tilt = np.radians(45.0) * np.sqrt(gen.random(n))
    R = rot_z(gen.uniform(0, 2 * np.pi, n)) @ rot_y(tilt) @ rot_z(gen.uniform(0, 2 * np.pi, n)) @ rot_x(np.pi)
    return wc.tote2base @ pose_from_rt(R, local)


def build_library(n: int = 6000, rng: int = 0, size: int = LIBRARY_SIZE) -> dict[str, np.ndarray]:
    """Solve :func:`library_targets` for each arm and mount (library off) and keep ``size`` solutions.

    Returns
    -------
    dict of str to (size, 7) float32
        Keys ``{arm}_{mount}``: ``left_thesis``, ``left_stock``, ``right_thesis``, ``right_stock``.
    """
    from ..grasp import Grasps
    from .reach import ReachParams, filter_reachable
    from .roll import compensate_roll

    T = library_targets(n=n, rng=rng)
    out = {}
    for arm in ARMS:
        for mount in ("thesis", "stock"):
            g = Grasps(T, np.linspace(1, 0, len(T)), gripper="pincher" if arm == "left" else "vacuum", method="seeds")
            qs = []
            for grasps in (g, compensate_roll(g, arm, mount=mount)):
                kept, _ = filter_reachable(grasps, arm, mount=mount, params=ReachParams(stored_seeds=False), rng=rng)
                qs.append(kept.meta["q"])
            q = np.concatenate(qs)
            pick = np.random.default_rng(rng).permutation(len(q))[:size]
            out[f"{arm}_{mount}"] = q[np.sort(pick)].astype(np.float32)
    return out


def main(argv: list[str] | None = None) -> int:
    """Rebuild ``ik_seeds_baxter.npz`` and its sidecar (``python -m graspkit.robot.seedlib``)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m graspkit.robot.seedlib", description=main.__doc__)
    ap.add_argument("--out", type=Path, default=SEEDS_FILE)
    ap.add_argument("--targets", type=int, default=6000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    lib = build_library(a.targets, a.seed)
    np.savez_compressed(a.out, **lib)
    side = {
        "what": "Baxter IK solutions (rad, S0..W2, float32) used as the first seed of filter_reachable",
        "command": f"python -m graspkit.robot.seedlib --targets {a.targets} --seed {a.seed}",
        "targets": "library_targets(): uniform over the ARC'17 tote floor +-5 cm, 0-30 cm high, approach within "
                   "45 deg of straight down, uniform roll, as planned and after compensate_roll",
        "counts": {k: int(len(v)) for k, v in lib.items()},
    }
    a.out.with_suffix(".json").write_text(json.dumps(side, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
