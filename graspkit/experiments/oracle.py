"""The Table 4.1 oracle: can any grasp of a gripper lift an item, in any resting pose?

:func:`oracle_item` places the item in several stable poses, renders its segment, samples many
candidate grasps (6-DoF hands around the normals and top-down grasps) and judges them all with
the outcome model.  An item is liftable when enough placements have a grasp that lifts it.

References
----------
Thesis Table 4.1 (which gripper suits which item).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import GraspkitError

__all__ = ["oracle_item"]


def _oracle_poses(seg: np.ndarray, scene: Any, world: Any, gripper: str, n: int, g: np.random.Generator) -> np.ndarray:
    from ..training.data import sample_hand_candidates, sample_topdown_candidates, topdown_heights, topdown_poses

    if gripper == "vacuum":
        hands = sample_hand_candidates(seg, n, g, gripper="vacuum", max_tilt_deg=45.0, depth_range=(-0.003, 0.003))
        pts = seg[g.integers(0, len(seg), n)]
        top = topdown_poses(pts[:, :2], 0.0, pts[:, 2])
        return np.concatenate([hands, top])
    hands = sample_hand_candidates(seg, n, g, gripper=gripper)
    xy, roll = sample_topdown_candidates(seg, n, g)
    h = topdown_heights(world, xy, roll, gripper)
    depth = g.uniform(0.005, 0.04, len(xy))
    z = np.maximum(np.where(np.isfinite(h), h - depth, 0.004), 0.004)
    return np.concatenate([hands, topdown_poses(xy, roll, z)])


def oracle_item(item: str, gripper: str, *, placements: int = 6, candidates: int = 200, min_fraction: float = 0.5,
                rng: None | int | np.random.Generator = None) -> dict[str, Any]:
    """Can ``gripper`` lift ``item`` at all?  A search over grasp poses with the outcome model.

    The item rests in ``placements`` random stable poses, alone in the tote.  On each, a perfect
    render (no sensor noise, no segmentation leakage) gives its visible surface.  Candidate poses
    are scored with the outcome model, without robot imprecision (the thesis's test was hand-guided):

    * vacuum: cups against the surface normal (tilt up to 45 deg) and straight down on visible points;
    * Pincher: 6-DoF hands around surface normals (:func:`~graspkit.training.data.sample_hand_candidates`)
      and top-down hands on HAF's roll grid at a random bite of 0.5-4 cm below the top under the hand.

    Parameters
    ----------
    item : str
    gripper : {"vacuum", "pincher"} or any gripper name
    placements, candidates : int
        Placements, and candidates per sampler and placement.
    min_fraction : float
        Liftable when at least this fraction of placements has a successful pose.
    rng : None, int or Generator

    Returns
    -------
    dict
        ``liftable``, ``placements``, ``placements_ok``, ``poses``, ``success_fraction`` (successful
        poses / poses), ``main_failure`` (most frequent reason and detail among failed poses),
        ``reasons`` (failed poses per thesis category).

    References
    ----------
    Thesis section 4.1.1 (the preliminary object-to-gripper matching) and Table 4.1.
    """
    from ..evaluate import reasons as R
    from ..training.data import outcome_batch, scene_world
    from .._validate import as_rng
    from ..scene import make_scene, render, segment

    g = as_rng(rng)
    ok_placements = 0
    n_poses = 0
    n_ok = 0
    codes: dict[int, int] = {}
    for _ in range(placements):
        scene = make_scene([item], rng=g)
        frame = render(scene, noise=None, rng=g)
        try:
            seg = np.asarray(segment(frame, scene.items[0].label, leakage_px=0, rng=g).points)
        except GraspkitError:
            continue
        if len(seg) < 10:
            continue
        world = scene_world(scene, 0)
        poses = _oracle_poses(seg, scene, world, gripper, candidates, g)
        if not len(poses):
            continue
        out = outcome_batch(scene, 0, poses, gripper, world=world)
        s = out.success
        n_poses += len(s)
        n_ok += int(s.sum())
        ok_placements += int(s.any())
        vals, cnt = np.unique(out.code[~s], return_counts=True)
        for v, c in zip(vals.tolist(), cnt.tolist()):
            codes[v] = codes.get(v, 0) + c
    reasons: dict[str, int] = {}
    for c, k in codes.items():
        reasons[R.reason_of(c)] = reasons.get(R.reason_of(c), 0) + k
    main = ""
    if codes:
        top = max(codes, key=codes.get)
        main = f"{R.reason_of(top)}: {R.short_text(top)}"
    return {"liftable": ok_placements >= min_fraction * placements and ok_placements > 0,
            "placements": placements, "placements_ok": ok_placements, "poses": n_poses,
            "success_fraction": n_ok / n_poses if n_poses else 0.0, "main_failure": main, "reasons": reasons}
