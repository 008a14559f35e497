"""Helpers shared by the ``graspkit`` command and its feature subcommands.

A leaf: it imports nothing of graspkit but :mod:`graspkit.errors`, so every ``cli`` module can
use it without loading the root command (or each other).
"""

from __future__ import annotations

import json
import math
import sys
import time
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import GraspkitError

__all__ = ["parse_params", "fmt_vec", "grasp_table", "package_data_dir", "progress_printer"]


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_params(items: Sequence[str] | None) -> dict[str, Any]:
    """``--param NAME=VALUE`` options as a dict (values parsed as JSON when they are JSON)."""
    params: dict[str, Any] = {}
    for item in items or ():
        if "=" not in item:
            raise GraspkitError(f"--param expects NAME=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        params[key.strip()] = _parse_value(value)
    return params


def fmt_vec(v: Any) -> str:
    """A vector as ``(+x.xxx, +y.yyy, ...)``, e.g. a position in metres."""
    return "(" + ", ".join(f"{float(x):+.3f}" for x in v) + ")"


def grasp_table(grasps: Any, top: int | None = None) -> str:
    """A plain-text table of grasps: rank, score, position, approach, closing, width."""
    rows = [f"{'#':>3}  {'score':>9}  {'position (m)':<26}  {'approach z':<26}  {'closing x':<26}  {'width':>6}"]
    for i, g in enumerate(grasps):
        if top is not None and i >= top:
            break
        width = "" if not math.isfinite(g.width) else f"{g.width:.3f}"
        rows.append(f"{i:>3}  {g.score:>9.4f}  {fmt_vec(g.position):<26}  {fmt_vec(g.approach):<26}  "
                    f"{fmt_vec(g.closing):<26}  {width:>6}")
    if not len(grasps):
        rows.append(f"  (no grasp: {grasps.reason or 'empty'})")
    return "\n".join(rows)


def package_data_dir() -> Path:
    """The package's data folder, where the shipped model files live."""
    with resources.as_file(resources.files("graspkit") / "data") as p:
        return Path(p)


def progress_printer() -> Callable[[str], None]:
    """A progress callback that prints each message with the seconds since its creation."""
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        sys.stdout.write(f"[{time.perf_counter() - t0:7.1f} s] {msg}\n")
        sys.stdout.flush()

    return say
