"""How well could HAF do at best?  An oracle on the simulator's own labels.

:func:`oracle_ceiling` replaces the SVM by the truth: every window HAF would test on a rendered
segment is labelled by the outcome model, the labels (+1 / -1) go through HAF's 5 x 9 smoothing
and best-cell rule, and the chosen grasp is executed many times under the trials' robot
imprecision.  Its success rate bounds what any HAF classifier can reach with the same grid,
rolls, grasp-height rule and gripper; the gap to the trained model is the classifier's share.

References
----------
Thesis sections 3.1.1 and 4.1.3 (isolated-object tests), 5.3 (robot imprecision).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..grippers import GripperSpec, get_gripper
from ..haf.detect import cell_poses, evaluated_windows, grasp_heights, rank_cells, smooth_values
from ..haf.grid import height_grids
from ..haf.params import HAFDetectParams, HAFGridParams

__all__ = ["oracle_ceiling"]


def oracle_ceiling(items: Sequence[str], gripper: str | GripperSpec = "pincher", *, scenes: int = 10,
                   executions: int = 40, rng: None | int | np.random.Generator = None,
                   position_error_m: float = 0.01, angle_error_deg: float = 1.0) -> dict[str, dict[str, Any]]:
    """Success of HAF's best cell when the window labels are the outcome model's truth.

    Parameters
    ----------
    items : list of str
        Catalog items, each tested alone in ``scenes`` fresh scenes.
    gripper : str or GripperSpec
    scenes : int
        Scenes per item.
    executions : int
        Executions of the chosen grasp per scene under imprecision.
    position_error_m, angle_error_deg : float
        Robot imprecision (the trials' default: 1 cm, 1 deg).

    Returns
    -------
    dict
        Per item: ``success`` (mean over scenes, a scene without any good window counts 0),
        ``nominal`` (share of scenes with at least one good window), ``per_scene`` rates.
    """
    from .data import label_grasps, sample_scenes, scene_world
    from ..evaluate.imprecision import ImprecisionParams, perturb_poses
    from .._validate import as_rng

    g = as_rng(rng)
    spec = get_gripper(gripper)
    gp, dp = HAFGridParams(), HAFDetectParams()
    noise = ImprecisionParams(position_error_m, angle_error_deg)
    out: dict[str, dict[str, Any]] = {}
    for item in items:  # loop over items and scenes; windows are labelled in one batch per scene
        rates, graspable = [], 0
        for scene, _, seg, k in sample_scenes([item], scenes, rng=g, clutter=1):
            world = scene_world(scene, k)
            grids = height_grids(seg.points, gp)
            tested = evaluated_windows(grids, gp.search_area, dp)
            r, i, j = np.nonzero(tested)
            poses = cell_poses(grids, r, i, j, grasp_heights(grids, spec, dp)[r, i, j])
            ok = np.asarray(label_grasps(scene, k, poses, spec, world=world)[0], dtype=bool)
            if not ok.any():
                rates.append(0.0)
                continue
            graspable += 1
            values = np.full(grids.shape, np.nan)
            values[r, i, j] = np.where(ok, 1.0, -1.0)
            cells, _, _ = rank_cells(smooth_values(values, tested, dp), dp.tie_tol)
            best = cells[0]
            m = int(np.flatnonzero((r == best[0]) & (i == best[1]) & (j == best[2]))[0])
            executed = perturb_poses(np.repeat(poses[m][None], executions, axis=0), noise, rng=g)
            rates.append(float(np.mean(label_grasps(scene, k, executed, spec, world=world)[0])))
        out[item] = {"success": float(np.mean(rates)) if rates else 0.0,
                     "nominal": graspable / max(len(rates), 1), "per_scene": [round(x, 3) for x in rates]}
    return out
