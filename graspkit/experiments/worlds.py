"""The robust pick against the nominal one in two simulated worlds: the default one and a harsher one.

graspkit's simulator is one model of the world.  A planner whose margins are tuned to it can lose
them in another.  This experiment runs every isolated-item strategy twice, once with the nominal
pick (the planner's own order, and for CNA the thesis's fixed 1 cm pinch: ``rank="nominal",
soft=False``) and once with the defaults, in two worlds:

* ``default``: the simulator's defaults (SR300 depth noise, 2 px of segmentation leakage) with
  1 cm / 2 deg of arm error;
* ``harsh``: clean segments (the item's pixels alone, so a flat item's segment holds its top only),
  Kinect v2 depth noise (about 4x the SR300's) and 1.5 cm / 3 deg of arm error, while the planners
  keep their default ``imprecision=(0.01, 2.0)``.

Both get the rest of the frame as ``obstacles``.  The items are those of each strategy in the
strategy table (CNA) or of the AGILE-vs-HAF comparison (HAF, AGILE); the seeds are those of
:func:`graspkit.evaluate.trials.isolated_trials`, so both picks see the same scenes.

Command::

    graspkit worlds --attempts 3 --workers 2 --out docs/robust/worlds.md
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["WORLDS", "PICKS", "STRATEGIES", "robust_vs_nominal", "worlds_markdown", "write_worlds"]

#: Isolated-item strategies compared (planner, gripper).
STRATEGIES = (("cna", "vacuum"), ("cna", "pincher"), ("haf", "pincher"), ("agile", "pincher"))

#: The nominal pick and the robust one (planner keywords; ``soft`` is CNA's only).
PICKS = {"nominal": {"rank": "nominal", "soft": False}, "robust": {}}


def _worlds() -> dict[str, dict[str, Any]]:
    from ..evaluate.imprecision import ImprecisionParams
    from ..scene import SENSOR_NOISE

    return {
        "default": {"noise": ImprecisionParams(position_error_m=0.01, angle_error_deg=2.0), "leakage_px": 2,
                    "sensor_noise": "default"},
        "harsh": {"noise": ImprecisionParams(position_error_m=0.015, angle_error_deg=3.0), "leakage_px": 0,
                  "sensor_noise": SENSOR_NOISE["kinect2"]},
    }


#: World names, in report order.
WORLDS = ("default", "harsh")


def _items(planner: str, gripper: str, items: Sequence[str] | None) -> list[tuple[str, dict[str, Any]]]:
    from ..scene.catalog import load_catalog
    from ..strategy import load_strategy_table
    from .runner import strategy_items

    table = load_strategy_table()
    if planner == "cna":
        return [(n, p) for n, p, _ in strategy_items(table, planner, gripper, items)]
    catalog = load_catalog()  # the AGILE-vs-HAF items of graspkit experiments
    names = [n for n in catalog if catalog[n].pincher
             or (n in table and any(s.planner == "haf" for s in table.strategies(n)))]
    return [(n, {}) for n in names if items is None or n in items]


def robust_vs_nominal(*, attempts: int = 3, seed: int = 0, worlds: Sequence[str] = WORLDS,
                      strategies: Sequence[tuple[str, str]] = STRATEGIES, items: Sequence[str] | None = None,
                      workers: int = 1) -> dict[str, Any]:
    """Success of the nominal and the robust pick per strategy and world.

    Parameters
    ----------
    attempts : int
        Attempts per item (scenes), the same for both picks.
    seed : int
    worlds : sequence of str
        Names from :data:`WORLDS`.
    strategies : sequence of (str, str)
        (planner, gripper) pairs.
    items : sequence of str, optional
        Restrict every strategy to these items (default: each strategy's own items).
    workers : int
        Local worker processes of :func:`~graspkit.evaluate.trials.isolated_trials`.

    Returns
    -------
    dict
        ``rows``: one per (world, strategy) with ``items``, ``nominal`` and ``robust`` (% success over
        the items' attempts) and ``per_item`` ({item: [nominal, robust] successes}); ``config``.
    """
    from ..evaluate.trials import isolated_trials

    if not isinstance(attempts, (int, np.integer)) or attempts < 1:
        raise InvalidParameterError(f"attempts must be a positive integer, got {attempts!r}")
    table = _worlds()
    unknown = [w for w in worlds if w not in table]
    if unknown:
        raise InvalidParameterError(f"unknown world(s) {unknown}; choose from {list(WORLDS)}")
    rows = []
    t0 = time.perf_counter()
    for world in worlds:
        for planner, gripper in strategies:
            per_item: dict[str, list[int]] = {}
            for item, params in _items(planner, gripper, items):
                counts = []
                for kw in PICKS.values():
                    pp = {**params, **kw}
                    if planner != "cna":
                        pp.pop("soft", None)
                    res = isolated_trials(planner, [item], gripper, int(attempts), rng=seed, planner_params=pp,
                                          obstacles=True, progress=False, workers=workers, **table[world])
                    counts.append(int(sum(r.success for r in res.records)))
                per_item[item] = counts
            n = max(len(per_item) * attempts, 1)
            rows.append({"world": world, "planner": planner, "gripper": gripper, "items": len(per_item),
                         "nominal": 100.0 * sum(c[0] for c in per_item.values()) / n,
                         "robust": 100.0 * sum(c[1] for c in per_item.values()) / n, "per_item": per_item})
    config = {"attempts": int(attempts), "seed": int(seed), "seconds": round(time.perf_counter() - t0, 1),
              "worlds": {w: {"position_error_m": table[w]["noise"].position_error_m,
                             "angle_error_deg": table[w]["noise"].angle_error_deg,
                             "leakage_px": table[w]["leakage_px"],
                             "sensor": "kinect2" if table[w]["sensor_noise"] != "default" else "default"}
                         for w in worlds}}
    return {"rows": rows, "config": config}


def worlds_markdown(result: dict[str, Any]) -> str:
    """The result as a markdown table (success %, nominal / robust)."""
    cfg = result["config"]
    lines = [f"Success over {cfg['attempts']} attempts per item (seed {cfg['seed']}), nominal / robust pick:", "",
             "| world | strategy | items | nominal | robust |", "|---|---|---:|---:|---:|"]
    for r in result["rows"]:
        lines.append(f"| {r['world']} | {r['planner'].upper()} + {r['gripper']} | {r['items']} | "
                     f"{r['nominal']:.1f} % | {r['robust']:.1f} % |")
    return "\n".join(lines) + "\n"


def write_worlds(result: dict[str, Any], out: str | Path) -> Path:
    """Write the markdown table to ``out`` and the numbers beside it (``.json``), each atomically."""
    from ..cloud._fileio import atomic_write_bytes

    out = Path(out)
    atomic_write_bytes(out, worlds_markdown(result).encode())
    atomic_write_bytes(out.with_suffix(".json"), (json.dumps(result, indent=1, sort_keys=True) + "\n").encode())
    return out
