"""Rebuild the shipped item-model archive (``graspkit/data/arc2017_models.npz``) from the scans.

``python -m graspkit.scene.archive SHARED_DATA_DIR [OUT.npz]`` repairs every scanned catalog item
(:func:`graspkit.scene.meshes.repair_scan`), computes the stable poses of all items and writes the
archive (deterministic).  It sits above both :mod:`.meshes` and :mod:`.catalog`, which it uses.

References
----------
Thesis section 4.1 (the ARC'17 items); docs/scenes.md (item models).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import trimesh

from ..cloud.io import atomic_savez
from .catalog import load_catalog
from .meshes import MODEL_ARCHIVE, box_mesh, cylinder_mesh, repair_scan, stable_poses

__all__ = ["build_model_archive", "main"]


def build_model_archive(shared_data: Path | str, out_path: Path | str = MODEL_ARCHIVE) -> dict[str, Any]:
    """Repair every scanned catalog item from ``shared_data``, compute all stable poses, write the archive.

    Parameters
    ----------
    shared_data : Path
        The ``shared/data`` folder (with ``arc2017_items/meshes``).
    out_path : Path
        Where to write the ``.npz``.

    Returns
    -------
    dict
        Per item: model, faces, volume (m^3) and number of stable poses, for the record.
    """
    shared_data = Path(shared_data)
    arrays: dict[str, np.ndarray] = {}
    info: dict[str, Any] = {}
    for name, spec in sorted(load_catalog(include_registered=False).items()):
        if spec.mesh_path is not None:
            scan = repair_scan(shared_data / spec.mesh_path, dimensions_m=spec.scan_dimensions_m, model=spec.scan_model)
            arrays[f"{name}/vertices"] = scan.vertices.astype(np.float32)
            arrays[f"{name}/faces"] = scan.faces.astype(np.int32)
        if spec.shape == "mesh":
            # poses of exactly the model that is loaded back (float32 vertices)
            mesh = trimesh.Trimesh(arrays[f"{name}/vertices"].astype(np.float64), arrays[f"{name}/faces"], process=False)
        elif spec.shape == "cylinder":
            mesh = cylinder_mesh(spec.dimensions_m)
        else:
            mesh = box_mesh(spec.dimensions_m)
        tfs, probs = stable_poses(mesh)
        arrays[f"{name}/poses"] = tfs
        arrays[f"{name}/pose_probs"] = probs
        info[name] = {
            "shape": spec.shape,
            "model": spec.scan_model,
            "faces": int(len(mesh.faces)),
            "volume_m3": float(mesh.volume),
            "stable_poses": int(len(probs)),
        }
    atomic_savez(out_path, **arrays)
    return info


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: rebuild the repaired-scan archive from the shared data folder."""
    parser = argparse.ArgumentParser(prog="python -m graspkit.scene.archive", description=main.__doc__)
    parser.add_argument("shared_data", help="the shared/data folder with arc2017_items/")
    parser.add_argument("out", nargs="?", default=str(MODEL_ARCHIVE), help="output .npz")
    args = parser.parse_args(argv)
    info = build_model_archive(args.shared_data, args.out)
    sys.stdout.write(json.dumps(info, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
