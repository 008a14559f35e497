"""Golden outputs: every planner on every bundled real cloud, and one seeded quick experiments run.

They pin behaviour across restructurings: ``tests/test_golden.py`` recomputes them and compares the
JSON exactly.  Regenerate (only when a change of results is intended, and say so in the commit)::

    python tests/golden/golden.py
"""

from __future__ import annotations

import json
import re
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
DATA = HERE.parent / "data" / "clouds"
PLANNERS_JSON = HERE / "planners.json"
EXPERIMENTS_JSON = HERE / "experiments_quick.json"

#: (method, gripper) pairs, gripper None = the planner's default.
COMBOS = (
    ("centroid", "vacuum"),
    ("cna", "vacuum"),
    ("cna", "pincher"),
    ("haf", "pincher"),
    ("haf", "wide"),
    ("agile", "pincher"),
    ("clutter", None),
)

_TIMING = re.compile(r"(_s|_ms|^timings?|^time|^seconds|^wall|^elapsed)$")


def _strip_timing(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _strip_timing(v) for k, v in obj.items() if not _TIMING.search(str(k))}
    if isinstance(obj, list):
        return [_strip_timing(v) for v in obj]
    return obj


def cloud_files() -> list[Path]:
    return sorted(DATA.glob("*/*.pcd"))


def planner_outputs() -> dict[str, Any]:
    import graspkit
    from graspkit.cloud.io import read_cloud

    out: dict[str, Any] = {}
    for path in cloud_files():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cloud = read_cloud(path)
            up = (0.0, -1.0, 0.0) if path.parent.name == "pcl" and path.stem.startswith("test") else (0.0, 0.0, 1.0)
            for method, gripper in COMBOS:
                key = f"{path.parent.name}/{path.stem}|{method}|{gripper or 'default'}"
                try:
                    grasps = graspkit.plan_grasps(cloud, method, gripper, rng=0, up=up)
                    out[key] = _strip_timing(grasps.to_dict())
                except graspkit.errors.GraspkitError as exc:
                    out[key] = {"error": type(exc).__name__}
    return json.loads(json.dumps(out))


def experiments_output() -> dict[str, Any]:
    from graspkit.experiments.runner import quick_params, run_experiments

    with tempfile.TemporaryDirectory():
        res = run_experiments(quick_params(seed=0, attempts=2), progress=False)
    data = res.to_dict() if hasattr(res, "to_dict") else res
    data = _strip_timing(json.loads(json.dumps(data, default=str)))
    data.pop("versions", None)
    return data


def main() -> int:
    PLANNERS_JSON.write_text(json.dumps(planner_outputs(), indent=0, sort_keys=True) + "\n")
    EXPERIMENTS_JSON.write_text(json.dumps(experiments_output(), indent=0, sort_keys=True) + "\n")
    print(f"wrote {PLANNERS_JSON} and {EXPERIMENTS_JSON}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
