"""The work cell: where the tote and the storage bin stand relative to Baxter's base.

The default is the ARC'17 layout shipped as ``graspkit/data/workcell_arc2017.json`` (a documented
judgement: the thesis gives no numbers).  The tote frame is the scene world of
:mod:`graspkit.scene` (inner floor centre, z up), so a cloud rendered in a scene has
``cloud2base = workcell.tote2base``.

References
----------
Thesis section 1.2 (Figure 1.3, the RobinLab cell), 5.3 (Figure 5.1).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelFileError
from ..transforms import pose_from_rt, rot_x, rot_y, rot_z

__all__ = ["Workcell", "load_workcell", "pose_from_xyz_rpy", "default_cloud2base", "CLOUD2BASE_HELP"]

#: What the command line says about its default ``cloud2base`` (``graspkit robot check``, ``graspkit pick``).
CLOUD2BASE_HELP = ("cloud frame in Baxter's base frame: a 4x4 pose as JSON text or a JSON file, or 'identity'; "
                   "default: the tote pose of the ARC'17 work cell, graspkit/data/workcell_arc2017.json "
                   "(tote floor centre at x = 0.72 m, z = -0.33 m, z up), the frame of clouds rendered by "
                   "graspkit.scene")


def pose_from_xyz_rpy(xyz: Any, rpy: Any) -> np.ndarray:
    """(4, 4) pose from a translation (m) and URDF-style roll, pitch, yaw (rad, fixed axes)."""
    r, p, y = (float(v) for v in rpy)
    return pose_from_rt(rot_z(y) @ rot_y(p) @ rot_x(r), np.asarray(xyz, dtype=np.float64))


@dataclass(frozen=True)
class Workcell:
    """Container poses in Baxter's base frame.

    Attributes
    ----------
    name : str
    tote2base, bin2base : (4, 4) float
        Poses of the tote's and the bin's inner floor centre frames (z up).
    tote_inner_size, bin_inner_size : (3,) float
        Inner length, width, height (m).
    source : str
        Where the numbers come from.
    """

    name: str
    tote2base: np.ndarray
    bin2base: np.ndarray
    tote_inner_size: tuple[float, float, float]
    bin_inner_size: tuple[float, float, float]
    source: str = ""

    def tote_grid(self, spacing: float = 0.05, height: float = 0.05, margin: float = 0.05) -> np.ndarray:
        """(N, 3) points in the base frame on a grid over the tote floor.

        Parameters
        ----------
        spacing : float
            Grid step (m).
        height : float
            Height above the tote floor (m).
        margin : float
            Distance kept from the walls (m).
        """
        sx, sy, _ = self.tote_inner_size
        xs = np.arange(-sx / 2 + margin, sx / 2 - margin + 1e-9, spacing)
        ys = np.arange(-sy / 2 + margin, sy / 2 - margin + 1e-9, spacing)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        local = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, height)], axis=1)
        return local @ self.tote2base[:3, :3].T + self.tote2base[:3, 3]


def load_workcell(path: str | Path | None = None) -> Workcell:
    """Read a work-cell JSON file (default: the bundled ARC'17 layout).

    Raises
    ------
    ModelFileError
        When the file is missing or lacks the ``tote``/``storage_bin`` poses.
    """
    try:
        if path is None:
            text = (resources.files("graspkit") / "data" / "workcell_arc2017.json").read_text()
        else:
            text = Path(path).read_text()
        data = json.loads(text)
        tote, sbin = data["tote"], data["storage_bin"]
        return Workcell(
            name=str(data.get("name", "workcell")),
            tote2base=pose_from_xyz_rpy(tote["pose"]["xyz"], tote["pose"]["rpy"]),
            bin2base=pose_from_xyz_rpy(sbin["pose"]["xyz"], sbin["pose"]["rpy"]),
            tote_inner_size=tuple(float(v) for v in tote["inner_size"]),
            bin_inner_size=tuple(float(v) for v in sbin["inner_size"]),
            source=str(data.get("source", "")),
        )
    except FileNotFoundError as exc:
        raise ModelFileError(f"work-cell file not found: {path}") from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"not a work-cell file ({path or 'bundled default'}): {exc}") from None


def default_cloud2base() -> np.ndarray:
    """The default pose of a cloud's frame in Baxter's base frame: the work cell's tote pose.

    Returns
    -------
    (4, 4) float
        ``load_workcell().tote2base`` of the bundled ``graspkit/data/workcell_arc2017.json``; the
        frame of clouds rendered by :mod:`graspkit.scene` (tote floor centre, z up).
    """
    return load_workcell().tote2base
