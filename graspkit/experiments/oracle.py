"""The Table 4.1 oracle: can any grasp of a gripper lift an item, in any resting pose?

:func:`oracle_item` places the item in several stable poses, renders its segment, samples many
candidate grasps (6-DoF hands around the normals and top-down grasps) and judges them all with
the outcome model.  An item is liftable when enough placements have a grasp that lifts it.

References
----------
Thesis Table 4.1 (which gripper suits which item).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import GraspkitError

__all__ = ["oracle_item", "achievable_share", "ACHIEVABLE_DEFINITION"]

#: How :func:`achievable_share` is defined, as the pages print it.
ACHIEVABLE_DEFINITION = (
    "Share of the achievable: over the items a strategy ran on that the Table 4.1 oracle can lift with the "
    "strategy's gripper, the strategy's mean success divided by the oracle's mean success on the same items. "
    "The oracle's success on an item is the fraction of its random resting poses in which some grasp of that "
    "gripper lifts it (placements with a successful pose / placements; no robot imprecision), i.e. what a "
    "planner that always found the best grasp would reach. Items the oracle cannot lift are left out of both "
    "means (nothing is achievable there); the pages list how many. The share can exceed 100 %: the oracle "
    "samples a few placements and candidate poses, and the trials' own scenes differ.")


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


def achievable_share(per_item: Mapping[str, float], oracle: Mapping[str, Mapping[str, Mapping[str, Any]]],
                     gripper: str) -> dict[str, Any]:
    """A strategy's success as a share of what the Table 4.1 oracle shows achievable (see
    :data:`ACHIEVABLE_DEFINITION`).

    Parameters
    ----------
    per_item : dict
        The strategy's success % per item.
    oracle : dict
        ``{item: {gripper: oracle_item(...) result}}``.
    gripper : str
        The strategy's gripper (``"vacuum"``, ``"pincher"``), or ``"best"`` for a strategy that
        chooses its gripper per item (the Picker): an item counts when some gripper lifts it, and
        its oracle success is the better gripper's.

    Returns
    -------
    dict
        ``share`` (%; NaN when no item is liftable or the oracle was not run), ``items`` (liftable
        items counted), ``left_out`` (items without an oracle verdict or not liftable), ``success``
        (% mean over the counted items) and ``oracle`` (% mean oracle success over them).
    """
    def ceiling(entry: Mapping[str, Any]) -> float:
        return 100.0 * entry["placements_ok"] / max(int(entry["placements"]), 1) if entry.get("liftable") else 0.0

    if gripper == "best":
        best = {n: max((ceiling(e) for e in oracle.get(n, {}).values()), default=0.0) for n in per_item}
    else:
        best = {n: ceiling(oracle.get(n, {}).get(gripper, {})) for n in per_item}
    ok = [n for n in per_item if best[n] > 0]
    o = [best[n] for n in ok]
    s = [float(per_item[n]) for n in ok]
    mean_o = float(np.mean(o)) if o else float("nan")
    mean_s = float(np.mean(s)) if s else float("nan")
    share = 100.0 * mean_s / mean_o if o and mean_o > 0 else float("nan")
    return {"share": share, "items": len(ok), "left_out": len(per_item) - len(ok), "success": mean_s, "oracle": mean_o}
