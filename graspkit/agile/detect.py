"""The AGILE detector: a thin chain of the stages, gpd style.

``cloud -> voxel filter -> normals -> samples -> Taubin frames -> hand candidates -> antipodal
labels + HOG descriptors -> SVM -> filters (score, workspace, approach) -> handles -> Grasps``.

:func:`find_hands` runs the geometric part (shared by detection and training);
:func:`detect` adds the classifier, the filters and the handles.

References
----------
Thesis section 3.1.2, Figs. 3.5-3.6; ten Pas and Platt, ISRR 2015.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..cloud.filters import voxel_grid
from ..cloud.normals import estimate_normals
from ..cloud.types import Cloud
from ..errors import EmptyCloudError, InvalidParameterError
from ..grasp import Grasps
from ..grippers import GripperSpec
from .antipodal import FULL_ANTIPODAL, HALF_ANTIPODAL, antipodal_labels
from .candidates import Hands, generate_hands
from .classifier import AgileModel
from .descriptors import hand_descriptors
from .frames import LocalFrames, taubin_frames
from .handles import HandleSet, find_handles
from .topdown import concat_frames, top_frames, top_samples
from .params import (AntipodalParams, CandidateParams, DescriptorParams, DetectParams, FrameParams,
                     HandleParams)

__all__ = ["HandSearch", "AgileResult", "prepare_cloud", "orient_normals_auto", "spread_candidates", "find_hands",
           "detect"]


@dataclass
class HandSearch:
    """The geometric part of AGILE on one cloud.

    Attributes
    ----------
    points : (N, 3) float
        The (voxel-filtered) cloud the hands were searched in (m).
    normals : (N, 3) float
        Its oriented unit normals.
    frames : LocalFrames
        The sampled local frames.
    hands : Hands
        Collision-free hands with their closing regions.
    antipodal : (M,) int
        Antipodal class of each hand (0 none, 1 half, 2 full).
    hand_points : (N', 3) float
        The (coarser) cloud the hands were collision-checked against (m).
    timing : dict of str to float
        Seconds per stage.
    n_top : int
        The last ``n_top`` frames are the top-down ones (:mod:`graspkit.agile.topdown`).
    """

    points: np.ndarray
    normals: np.ndarray
    frames: LocalFrames
    hands: Hands
    antipodal: np.ndarray
    hand_points: np.ndarray
    timing: dict[str, float] = field(default_factory=dict)
    n_top: int = 0


@dataclass
class AgileResult:
    """Everything :func:`detect` computed (for plots and diagnostics).

    Attributes
    ----------
    search : HandSearch
    svm_value : (M,) float
        SVM value of every hand (-inf for hands the geometric filters dropped before
        classification).
    kept : (M,) bool
        Hands that passed the score, antipodal, workspace and approach filters.
    handles : HandleSet
        Handles among the kept hands (indices into the kept hands).
    grasps : Grasps
        The ranked result.
    """

    search: HandSearch
    svm_value: np.ndarray
    kept: np.ndarray
    handles: HandleSet
    grasps: Grasps


def orient_normals_auto(normals: np.ndarray, points: np.ndarray, up: np.ndarray, organized: bool,
                        viewpoint: Any = "auto") -> np.ndarray:
    """Flip unoriented normals outwards.

    ``viewpoint`` a point: face it.  ``"auto"``: face the origin for an organized (camera-frame)
    cloud; otherwise point away from the cloud's centroid, except near-horizontal surfaces
    (within 45 degrees), which face ``up`` (a cloud seen from above).  None: leave them.
    """
    n = np.array(normals, dtype=np.float64)
    if viewpoint is None:
        return n
    if isinstance(viewpoint, str):
        if viewpoint != "auto":
            raise InvalidParameterError(f"viewpoint must be 'auto', None or 3 numbers, got {viewpoint!r}")
        if organized:
            ref = -points
        else:
            ref = points - np.nanmean(points, axis=0)
            along_up = n @ up
            ref = np.where((np.abs(along_up) >= np.cos(np.pi / 4))[:, None], up[None, :], ref)
    else:
        vp = np.asarray(viewpoint, dtype=np.float64).reshape(-1)
        if vp.shape != (3,) or not np.isfinite(vp).all():
            raise InvalidParameterError(f"viewpoint must be 3 finite numbers (m), got {viewpoint!r}")
        ref = vp[None, :] - points
    flip = np.einsum("ij,ij->i", n, ref) < 0
    n[flip] *= -1
    return n


def prepare_cloud(cloud: Cloud, *, up: np.ndarray, params: DetectParams) -> tuple[np.ndarray, np.ndarray]:
    """Finite points, voxel-filtered, with oriented normals.

    Returns
    -------
    points : (N, 3) float
    normals : (N, 3) float (NaN where a neighbourhood was degenerate)
    """
    pts = np.asarray(cloud.points, dtype=np.float64)
    pts = pts[np.isfinite(pts).all(1)]
    if len(pts) < 10:
        raise EmptyCloudError(f"AGILE needs at least 10 finite points, got {len(pts)}")
    if params.voxel_size is not None:
        pts = voxel_grid(pts, params.voxel_size).points
    nrm, _ = estimate_normals(pts, k=min(params.normals_k, len(pts)), viewpoint=None)
    nrm = orient_normals_auto(nrm, pts, up, cloud.is_organized, params.viewpoint)
    return pts, nrm


def find_hands(
    cloud: Cloud,
    gripper: GripperSpec,
    *,
    up: np.ndarray,
    rng: np.random.Generator,
    frame_params: FrameParams | None = None,
    candidate_params: CandidateParams | None = None,
    antipodal_params: AntipodalParams | None = None,
    detect_params: DetectParams | None = None,
    detection: bool = False,
    obstacles: np.ndarray | None = None,
) -> HandSearch:
    """Voxel filter, normals, samples, Taubin frames, hand candidates and antipodal labels.

    Samples are drawn uniformly without replacement among the points inside the workspace (all
    points when there are fewer than ``num_samples``).

    With ``detection`` (what :func:`detect` asks for), the detection-only options of
    ``detect_params`` apply: samples are drawn among one random point per cube of side
    ``sample_spacing`` (:func:`spread_candidates`), so that a small, densely sampled item is not
    searched many times over at nearly the same spot, and ``approach_sampling`` adds the top-down
    hands (:mod:`graspkit.agile.topdown`).  Without it (the training data) the sampling is
    agile_grasp's.  ``obstacles`` (K, 3) are points the hands must not touch either (m).
    """
    import time

    dp = detect_params or DetectParams()
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    pts, nrm = prepare_cloud(cloud, up=up, params=dp)
    t1 = time.perf_counter()
    timing["normals_s"] = t1 - t0
    cand = np.arange(len(pts))
    if dp.workspace is not None:
        lo, hi = _workspace(dp.workspace)
        cand = cand[np.all((pts >= lo) & (pts <= hi), axis=1)]
    if detection and dp.sample_spacing is not None:
        cand = spread_candidates(pts, cand, dp.sample_spacing, rng)
    n_s = min(dp.num_samples, len(cand))
    samples = np.sort(rng.choice(cand, size=n_s, replace=False)) if n_s else cand[:0]
    tree = cKDTree(pts)
    ref = np.nan_to_num(nrm[samples])
    frames = taubin_frames(pts, pts[samples], frame_params, tree=tree, reference_normals=ref)
    t2 = time.perf_counter()
    timing["frames_s"] = t2 - t1
    ap = antipodal_params or AntipodalParams()
    if dp.hand_voxel_size is not None and (dp.voxel_size is None or dp.hand_voxel_size > dp.voxel_size):
        coarse = voxel_grid(pts, dp.hand_voxel_size, fields={"normals": np.nan_to_num(nrm)})
        hpts, hnrm = coarse.points, coarse.fields["normals"]
        htree = cKDTree(hpts)
    else:
        hpts, hnrm, htree = pts, nrm, tree
    modes = {"both": ("surface", "top")}.get(dp.approach_sampling, (dp.approach_sampling,)) if detection else (
        "surface",)
    obs = None if obstacles is None or not len(obstacles) else voxel_grid(
        np.asarray(obstacles, dtype=np.float64), dp.hand_voxel_size or dp.voxel_size or 0.005).points
    hands, n_top = None, 0
    if "surface" in modes:
        hands = generate_hands(hpts, frames, gripper, candidate_params, normals=hnrm, antipodal=ap, tree=htree,
                               obstacles=obs)
    if "top" in modes:
        top = top_samples(frames.points[frames.valid], up, dp.top_spacing)
        cap = max(dp.num_samples // 8, 1)  # a whole scene (a table) has many columns: an even share of them
        if len(top) > cap:
            top = np.sort(rng.choice(top, cap, replace=False))
        cp = candidate_params or CandidateParams()
        tf = top_frames(frames.points[frames.valid][top], pts, up, radius=max(gripper.max_opening, 0.02),
                        num_yaws=dp.top_yaws, max_width=gripper.max_opening, band=cp.init_bite, tree=tree)
        tf = tf.take(np.flatnonzero(tf.valid))
        t = np.radians(dp.top_tilt_deg)
        tilts = np.array([0.0]) if t == 0 else np.array([0.0, -t, t])
        th = generate_hands(hpts, tf, gripper, candidate_params, normals=hnrm, antipodal=ap, tree=htree,
                            orientations=tilts, obstacles=obs)
        n_top = len(tf)
        if hands is None:
            hands, frames = th, tf
        else:
            hands, frames = Hands.concat(hands, th, len(frames)), concat_frames(frames, tf)
    t3 = time.perf_counter()
    timing["candidates_s"] = t3 - t2
    labels = antipodal_labels(hands, ap)
    timing["antipodal_s"] = time.perf_counter() - t3
    return HandSearch(pts, nrm, frames, hands, labels, hpts, timing, n_top)


def spread_candidates(points: np.ndarray, candidates: np.ndarray, spacing: float,
                      rng: np.random.Generator) -> np.ndarray:
    """One random index of ``candidates`` per occupied cube of side ``spacing`` (m), sorted.

    Parameters
    ----------
    points : (N, 3) float
    candidates : (K,) int
        Indices into ``points``.
    spacing : float
        Side of the cubes (m, > 0).
    rng : Generator
        Picks the point kept in each cube.

    Returns
    -------
    (K',) int
        ``K' <= K`` indices, at most one per cube.
    """
    if not len(candidates):
        return candidates
    perm = rng.permutation(candidates)
    key = np.floor(points[perm] / spacing).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return np.sort(perm[first])


def _obstacle_points(obstacles: Any) -> np.ndarray:
    from ..collision import ObstacleIndex

    return obstacles.points if isinstance(obstacles, ObstacleIndex) else np.asarray(obstacles, dtype=np.float64)


def _drop_colliding(hands: Hands, kept: np.ndarray, gripper: GripperSpec, obstacles: Any
                    ) -> tuple[np.ndarray, dict[str, int]]:
    """``kept`` without the hands whose swept tool hits ``obstacles``, and the drops by part."""
    from ..collision import REASON_NAMES, swept_collisions

    idx = np.flatnonzero(kept)
    widths = np.minimum(hands.widths[idx], gripper.max_opening)
    hits = swept_collisions(hands.poses[idx], gripper, obstacles, widths=widths)
    out = kept.copy()
    out[idx[hits.hit]] = False
    return out, {name: int((hits.reason == code).sum()) for code, name in REASON_NAMES.items()}


def _distinct(poses: np.ndarray, distance: float) -> np.ndarray:
    """Indices (sorted) of the first of each group of nearly identical poses, in their order.

    Two poses are one group when their centres fall in the same cube of side ``distance`` (m)
    and their approach and axis directions in the same cell of a 0.25 grid of the unit vector's
    components (about 15 degrees); the closing direction's sign does not count (the fingers
    are symmetric), so the axis enters up to its sign too.
    """
    ax = poses[:, :3, 1] * np.where(poses[:, :3, 1] @ np.array([0.57, 0.577, 0.583]) < 0, -1.0, 1.0)[:, None]
    key = np.concatenate([np.floor(poses[:, :3, 3] / distance), np.round(poses[:, :3, 2] / 0.25),
                          np.round(ax / 0.25)], axis=1).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return np.sort(first)


def _workspace(ws: Any) -> tuple[np.ndarray, np.ndarray]:
    arr = np.asarray(ws, dtype=np.float64)
    if arr.shape != (2, 3) or not np.isfinite(arr).all() or np.any(arr[0] > arr[1]):
        raise InvalidParameterError(f"workspace must be ((xmin, ymin, zmin), (xmax, ymax, zmax)) in m, got {ws!r}")
    return arr[0], arr[1]


def detect(
    cloud: Cloud,
    gripper: GripperSpec,
    model: AgileModel,
    *,
    up: np.ndarray,
    rng: np.random.Generator,
    frame_params: FrameParams | None = None,
    candidate_params: CandidateParams | None = None,
    antipodal_params: AntipodalParams | None = None,
    descriptor_params: DescriptorParams | None = None,
    handle_params: HandleParams | None = None,
    detect_params: DetectParams | None = None,
    obstacles: Any = None,
) -> AgileResult:
    """AGILE on one cloud: ranked hands, handles first.

    ``obstacles`` ((K, 3) points or a :class:`graspkit.collision.ObstacleIndex`, m) block the
    hand search like the cloud does, and every classified hand whose whole swept tool
    (:func:`graspkit.collision.swept_collisions`) hits them is dropped before the ranking, so
    that the hands returned are the best that clear (``info["dropped"]`` counts them by part).

    Returns
    -------
    AgileResult
        ``grasps``: handle representatives first (by handle size), then the other kept hands by
        SVM value.  Scores are ``1 + sigmoid(mean SVM value of the handle)`` for handles and
        ``sigmoid(SVM value)`` for single hands, so handles rank first and higher is better.
        ``meta``: ``handle_id`` (-1 for single hands), ``n_inliers``, ``svm_value``,
        ``antipodal`` (0/1/2), ``sample`` (index into the searched cloud).
    """
    import time

    dp = detect_params or DetectParams()
    desc_p = descriptor_params or model.descriptor
    if desc_p != model.descriptor:
        raise InvalidParameterError(
            f"the model was trained on descriptor {model.descriptor}, not {desc_p}; retrain or use its descriptor")
    search = find_hands(cloud, gripper, up=up, rng=rng, frame_params=frame_params,
                        candidate_params=candidate_params, antipodal_params=antipodal_params, detect_params=dp,
                        detection=True, obstacles=None if obstacles is None else _obstacle_points(obstacles))
    hands = search.hands
    t0 = time.perf_counter()
    m = len(hands)
    method = "agile"
    info = {"n_samples": int(len(search.frames) - search.n_top), "n_top_frames": int(search.n_top),
            "n_candidates": int(m),
            "n_full_antipodal": int((search.antipodal == FULL_ANTIPODAL).sum()),
            "n_half_antipodal": int((search.antipodal == HALF_ANTIPODAL).sum())}
    if not m:
        search.timing["classify_s"] = 0.0
        g = Grasps.empty("no collision-free hand encloses any point of the cloud", method=method,
                         gripper=gripper.name, timing=search.timing, **info)
        return AgileResult(search, np.zeros(0), np.zeros(0, bool), find_handles(np.zeros((0, 3)), np.zeros((0, 3)),
                                                                                 np.zeros((0, 3))), g)
    # the geometric filters first: only the hands they keep are described and classified
    kept = np.ones(m, dtype=bool)
    if dp.antipodal_filter != "none":
        need = FULL_ANTIPODAL if dp.antipodal_filter == "full" else HALF_ANTIPODAL
        kept &= search.antipodal >= need
    if dp.workspace is not None:
        lo, hi = _workspace(dp.workspace)
        kept &= np.all((hands.positions >= lo) & (hands.positions <= hi), axis=1)
    if dp.max_approach_angle_deg is not None:
        kept &= hands.approaches @ (-up) >= np.cos(np.radians(dp.max_approach_angle_deg)) - 1e-9
    svm = np.full(m, -np.inf)
    pre = np.flatnonzero(kept)
    info["n_classified"] = int(len(pre))
    if len(pre):
        svm[pre] = model.decision_function(hand_descriptors(hands.take(pre), desc_p))
    t1 = time.perf_counter()
    search.timing["classify_s"] = t1 - t0
    kept &= svm >= dp.min_score
    if obstacles is not None and kept.any():
        kept, info["dropped"] = _drop_colliding(hands, kept, gripper, obstacles)
    idx = np.flatnonzero(kept)
    if len(idx) > 4 * dp.max_grasps:  # handles are searched among the best hands only
        idx = idx[np.argsort(-svm[idx], kind="stable")[:4 * dp.max_grasps]]
    hs = find_handles(hands.positions[idx], hands.axes[idx], hands.approaches[idx], handle_params)
    search.timing["handles_s"] = time.perf_counter() - t1
    if not len(idx):
        g = Grasps.empty(f"no hand scored above min_score={dp.min_score} after the filters", method=method,
                         gripper=gripper.name, timing=search.timing, **info)
        return AgileResult(search, svm, kept, hs, g)
    sig = 1.0 / (1.0 + np.exp(-svm[idx]))
    n_in = np.zeros(len(idx), dtype=np.int64)
    score = sig.copy()
    is_rep = np.zeros(len(idx), dtype=bool)
    if len(hs):
        mean_svm = np.bincount(hs.handle_id[hs.handle_id >= 0], weights=svm[idx][hs.handle_id >= 0],
                               minlength=len(hs)) / hs.n_inliers
        score[hs.representative] = 1.0 + 1.0 / (1.0 + np.exp(-mean_svm))
        is_rep[hs.representative] = True
        n_in[hs.handle_id >= 0] = hs.n_inliers[hs.handle_id[hs.handle_id >= 0]]
    order = np.lexsort((-score, ~is_rep))
    if dp.dedupe_distance is not None:  # the best of nearly identical hands only
        order = order[_distinct(hands.poses[idx[order]], dp.dedupe_distance)]
    order = order[:dp.max_grasps]
    sel = idx[order]
    handle_id = np.where(is_rep[order], hs.handle_id[order], -1) if len(hs) else np.full(len(order), -1)
    meta = {"handle_id": handle_id, "n_inliers": np.where(is_rep[order], n_in[order], 1),
            "svm_value": svm[sel], "antipodal": search.antipodal[sel], "sample": hands.sample[sel],
            "member_of_handle": hs.handle_id[order] if len(hs) else np.full(len(order), -1)}
    info.update(n_kept=int(kept.sum()), n_handles=int(len(hs)), timing=search.timing)
    g = Grasps.from_poses(hands.poses[sel], score[order], hands.widths[sel], method=method, gripper=gripper.name,
                          meta=meta, info=info)
    return AgileResult(search, svm, kept, hs, g)
