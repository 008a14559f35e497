"""Time the in-process evaluate loop, to compare two checkouts of graspkit (run with each on PYTHONPATH).

``PYTHONPATH=<checkout> python benchmarks/serial_loop.py [LABEL]`` runs
``isolated_trials("cna", <first 10 catalog items>, "vacuum", 3, rng=0)`` three times after one warm-up
attempt and prints the three wall times (s) and their minimum.
"""

from __future__ import annotations

import sys
import time

from graspkit.evaluate import isolated_trials
from graspkit.evaluate.trials import resolve_items


def main() -> None:
    items = resolve_items("all")[:10]
    isolated_trials("cna", items[:1], "vacuum", 1, rng=0, progress=False)  # item models, planner: once per process
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        isolated_trials("cna", items, "vacuum", 3, rng=0, progress=False)
        times.append(round(time.perf_counter() - t0, 3))
    print(sys.argv[1] if len(sys.argv) > 1 else "", times, min(times))


if __name__ == "__main__":
    main()
