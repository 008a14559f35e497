"""Without the ``robot`` extra, robot functions say what to install and planning still works."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import json, sys
for name in ("pinocchio", "example_robot_data", "yourdfpy"):
    sys.modules[name] = None          # the import machinery then raises ImportError
import numpy as np
import graspkit
from graspkit.errors import GraspkitError, MissingDependencyError
from graspkit.robot import filter_reachable, load_arm, load_workcell

out = {}
cloud = graspkit.read_cloud(graspkit.data.sample("pcd2"))
grasps = graspkit.plan_grasps(cloud, method="cna", gripper="vacuum", rng=0)
out["n_grasps"] = len(grasps)
for label, call in (("load_arm", lambda: load_arm("right")),
                    ("filter_reachable", lambda: filter_reachable(grasps, arm="right",
                                                                  cloud2base=load_workcell().tote2base))):
    try:
        call()
    except MissingDependencyError as exc:
        out[label] = [str(exc), isinstance(exc, ImportError), isinstance(exc, GraspkitError)]
print(json.dumps(out))
"""


def test_robot_without_extra_names_the_install_command() -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["n_grasps"] > 0
    for label in ("load_arm", "filter_reachable"):
        message, is_import_error, is_graspkit_error = out[label]
        assert 'pip install "graspkit[robot]"' in message
        assert "pinocchio" in message
        assert is_import_error and is_graspkit_error
