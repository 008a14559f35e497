"""Training data for the learned planners: rendered scenes, candidate grasps, outcome-model labels.

The HAF and AGILE classifiers learn from labelled grasps on simulated clouds:

* :func:`sample_scenes` yields scenes with their render and the target item's segment;
* :func:`sample_topdown_candidates` / :func:`topdown_poses` / :func:`label_topdown`: top-down
  parallel-finger grasps at ``(x, y, roll)`` with a height policy (HAF);
* :func:`sample_hand_candidates`: 6-DoF hands around surface normals of a segment (AGILE);
* :func:`label_grasps`: labels of any poses.  It is the same batched outcome model as
  :func:`~graspkit.evaluate.grasp_outcome`: every ray of every pose goes to the ray engine in one
  call per chunk of 4096 poses;
* :func:`height_grid`: a top-down height image of a cloud, the input HAF's features are built on.

References
----------
Thesis sections 3.1.1 (HAF: height grids, SVM) and 3.1.2 (AGILE: hand candidates, antipodal
labels); issue "Simulated scenes and a grasp outcome model", part 5.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator, Sequence

import numpy as np

from ..cloud.types import PointsLike, as_points
from ..errors import InvalidParameterError
from ..grippers import GripperSpec, get_gripper
from .._validate import as_rng
from ..transforms import frame_from_approach, pose_from_rt
from ..evaluate.outcome import OutcomeBatch, OutcomeParams, evaluate_poses
from ..evaluate.world import ITEM, World, make_world

__all__ = [
    "TrainingScene", "sample_scenes", "scene_world", "label_grasps", "outcome_batch", "topdown_poses",
    "topdown_heights", "label_topdown", "sample_topdown_candidates", "sample_hand_candidates", "height_grid",
]


@dataclass
class TrainingScene:
    """One rendered training scene.

    Attributes
    ----------
    scene : graspkit.scene.Scene
    render : graspkit.scene.Render
    segment : graspkit.Cloud
        The target item's points as the vision pipeline hands them over (world frame, with leakage).
    item_index : int
        Index of the target in ``scene.items``.
    """

    scene: Any
    render: Any
    segment: Any
    item_index: int

    def __iter__(self) -> Iterator[Any]:  # so that ``scene, render, segment, i = ts`` works
        return iter((self.scene, self.render, self.segment, self.item_index))


def sample_scenes(
    items: str | Sequence[str],
    n: int,
    rng: None | int | np.random.Generator = None,
    *,
    clutter: int | tuple[int, int] = 1,
    camera: Any = None,
    noise: Any = "default",
    leakage_px: int = 2,
    min_points: int = 50,
    max_tries: int = 5,
) -> Iterator[TrainingScene]:
    """Yield ``n`` rendered scenes, each with one target item's segment.

    Parameters
    ----------
    items : "all", comma-separated str, or list of str
        Item names to draw from.
    n : int
        Number of scenes.
    rng : None, int or Generator
        Seed; the same seed gives the same scenes.
    clutter : int or (int, int)
        Items per scene (or a range, inclusive).  1 = an isolated item, as in the thesis's tests;
        more = a jumble, where the target is drawn among the visible items.
    camera : graspkit.scene.Camera, optional
    noise : NoiseParams, None or "default"
        Depth-sensor noise of the render.
    leakage_px : int
        Segmentation leakage.
    min_points : int
        The target must have at least this many points; otherwise the scene is redrawn.
    max_tries : int
        Redraws per scene before giving up on it (it is then skipped).

    Yields
    ------
    TrainingScene
        ``(scene, render, segment, item_index)``.
    """
    from ..scene import make_scene, render, segment
    from ..evaluate.trials import resolve_items

    if not isinstance(n, (int, np.integer)) or n < 0:
        raise InvalidParameterError(f"n must be a non-negative integer, got {n!r}")
    names = resolve_items(items)
    lo, hi = (clutter, clutter) if isinstance(clutter, (int, np.integer)) else tuple(clutter)
    if not 1 <= lo <= hi:
        raise InvalidParameterError(f"clutter must be >= 1 (or a range lo <= hi), got {clutter!r}")
    g = as_rng(rng)
    for _ in range(n):
        for _try in range(max_tries):
            k = int(g.integers(lo, hi + 1))
            chosen = [names[i] for i in g.choice(len(names), size=k, replace=k > len(names))]
            scene = make_scene(chosen, rng=g, clutter=k > 1)
            frame = render(scene, camera, noise=noise, rng=g)
            counts = np.array([((frame.labels == it.label) & frame.valid).sum() for it in scene.items])
            visible = np.flatnonzero(counts >= min_points)
            if not visible.size:
                continue
            idx = int(g.choice(visible))
            seg = segment(frame, scene.items[idx].label, leakage_px=leakage_px, rng=g)
            if len(seg) >= min_points:
                yield TrainingScene(scene, frame, seg, idx)
                break


def scene_world(scene: Any, item_index: int, params: OutcomeParams | None = None) -> World:
    """The :class:`~graspkit.evaluate.world.World` of one scene item (build once, label many times)."""
    return make_world(scene=scene, item_index=item_index, label_radius=(params or OutcomeParams()).label_radius)


def outcome_batch(scene: Any, item_index: int, poses: Any, gripper: str | GripperSpec, *,
                  params: OutcomeParams | None = None, world: World | None = None) -> OutcomeBatch:
    """Full outcome arrays (codes, numbers) of ``poses`` on ``scene.items[item_index]``."""
    w = world if world is not None else scene_world(scene, item_index, params)
    return evaluate_poses(w, poses, gripper, params)


def label_grasps(scene: Any, item_index: int, poses: Any, gripper: str | GripperSpec, *,
                 params: OutcomeParams | None = None, world: World | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Success labels of many grasp poses on one item of a scene (no robot imprecision).

    Parameters
    ----------
    scene : graspkit.scene.Scene
    item_index : int
        The target in ``scene.items``; the other items and the tote are obstacles.
    poses : (M, 4, 4) float
        Tool poses, world frame (z = approach, x = closing, origin = TCP).
    gripper : str or GripperSpec
        ``"pincher"``, ``"vacuum"``, ``WIDE_PARALLEL``, ``AGILE_HAND``...
    params : OutcomeParams, optional
    world : World, optional
        A prebuilt :func:`scene_world` to reuse across calls on the same scene.

    Returns
    -------
    success : (M,) bool
    reasons : (M,) object array of str
        The thesis category of each failure ("" for success).

    References
    ----------
    Thesis section 5.3 (failure categories).
    """
    out = outcome_batch(scene, item_index, poses, gripper, params=params, world=world)
    return out.success, out.reasons


def topdown_poses(xy: Any, roll: Any, z: Any) -> np.ndarray:
    """Top-down tool poses: approach -z, closing at angle ``roll`` from world +x about +z.

    Parameters
    ----------
    xy : (M, 2) float
        TCP positions (m).
    roll : (M,) or scalar float
        Closing-direction angle (rad) in the world x-y plane.
    z : (M,) or scalar float
        TCP heights (m).

    Returns
    -------
    (M, 4, 4) float
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    m = len(xy)
    roll = np.broadcast_to(np.asarray(roll, dtype=np.float64), (m,))
    z = np.broadcast_to(np.asarray(z, dtype=np.float64), (m,))
    closing = np.stack([np.cos(roll), np.sin(roll), np.zeros(m)], axis=-1)
    R = frame_from_approach(np.broadcast_to([0.0, 0.0, -1.0], (m, 3)), closing)
    return pose_from_rt(R, np.column_stack([xy, z]))


def topdown_heights(world: World, xy: Any, roll: Any, gripper: str | GripperSpec) -> np.ndarray:
    """Height of the item's top under the open hand's footprint at each ``(x, y, roll)`` (m; NaN if none).

    Rays straight down on a 5 x 3 grid over the hand's outer width (closing direction) by its depth.
    """
    spec = get_gripper(gripper)
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    m = len(xy)
    roll = np.broadcast_to(np.asarray(roll, dtype=np.float64), (m,))
    half_w = spec.outer_width / 2 if not spec.is_suction else spec.cup_radius
    half_d = spec.finger_depth / 2 if not spec.is_suction else spec.cup_radius
    gx, gy = np.meshgrid(np.linspace(-half_w, half_w, 5), np.linspace(-half_d, half_d, 3), indexing="ij")
    c, s = np.cos(roll)[:, None], np.sin(roll)[:, None]
    px = xy[:, 0, None] + c * gx.ravel() - s * gy.ravel()
    py = xy[:, 1, None] + s * gx.ravel() + c * gy.ravel()
    top = float(world.mesh.bounds[1, 2]) + 0.05
    origins = np.stack([px, py, np.full_like(px, top)], axis=-1)
    dirs = np.broadcast_to([0.0, 0.0, -1.0], origins.shape)
    dist, body, _ = world.cast(origins, dirs, normals=False)
    h = np.where(body == ITEM, top - dist, -np.inf).max(axis=1)
    return np.where(np.isfinite(h), h, np.nan)


def label_topdown(
    scene: Any,
    item_index: int,
    xy: Any,
    roll: Any,
    gripper: str | GripperSpec = "pincher",
    *,
    grasp_depth: float = 0.02,
    floor_clearance: float = 0.004,
    z: Any = None,
    params: OutcomeParams | None = None,
    world: World | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Labels of top-down grasps at ``(x, y, roll)`` (HAF's grasp parametrisation).

    The TCP height follows a simple policy unless ``z`` is given: ``grasp_depth`` below the item's
    top under the hand, but at least ``floor_clearance`` above the floor.  With no item under the
    hand the TCP goes to ``floor_clearance`` (the grasp then finds nothing and fails).

    Parameters
    ----------
    scene, item_index : see :func:`label_grasps`.
    xy : (M, 2) float
        TCP positions in the world x-y plane (m).
    roll : (M,) or scalar float
        Closing direction, radians from world +x.
    gripper : str or GripperSpec
        A parallel gripper (the Pincher, or e.g. ``WIDE_PARALLEL``).
    grasp_depth, floor_clearance : float
        Height policy (m).
    z : (M,) or scalar float, optional
        Explicit TCP heights instead of the policy.
    params : OutcomeParams, optional
    world : World, optional
        Reuse a prebuilt :func:`scene_world`.

    Returns
    -------
    success : (M,) bool
    reasons : (M,) object array of str
    z : (M,) float
        The TCP heights used (m).
    """
    w = world if world is not None else scene_world(scene, item_index, params)
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if z is None:
        top = topdown_heights(w, xy, roll, gripper)
        zz = np.maximum(np.where(np.isfinite(top), top - grasp_depth, floor_clearance), floor_clearance)
    else:
        zz = np.broadcast_to(np.asarray(z, dtype=np.float64), (len(xy),)).copy()
    poses = topdown_poses(xy, roll, zz)
    success, reasons = label_grasps(scene, item_index, poses, gripper, params=params, world=w)
    return success, reasons, zz


def sample_topdown_candidates(
    segment: PointsLike,
    n: int,
    rng: None | int | np.random.Generator = None,
    *,
    roll_step_deg: float = 15.0,
    jitter: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """Random top-down ``(x, y)`` near the segment's points and rolls on HAF's grid.

    Parameters
    ----------
    segment : (N, 3) points
    n : int
    rng : None, int or Generator
    roll_step_deg : float
        Rolls are multiples of this in [0, 180) deg (haf_grasping: 15 deg steps).
    jitter : float
        Gaussian jitter of the positions around sampled points (m).

    Returns
    -------
    xy : (n, 2) float
    roll : (n,) float (rad)
    """
    pts = as_points(segment)
    g = as_rng(rng)
    xy = pts[g.integers(0, len(pts), n), :2] + g.normal(scale=jitter, size=(n, 2))
    steps = max(1, int(round(180.0 / roll_step_deg)))
    roll = np.radians(roll_step_deg) * g.integers(0, steps, n)
    return xy, roll


def sample_hand_candidates(
    segment: PointsLike,
    n: int,
    rng: None | int | np.random.Generator = None,
    *,
    gripper: str | GripperSpec = "pincher",
    max_tilt_deg: float = 60.0,
    depth_range: tuple[float, float] = (-0.01, 0.03),
    up: Sequence[float] = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """6-DoF hand poses around a segment: approach against a surface normal, random roll and depth.

    Normals come from PCA over 20 neighbours (``graspkit.cloud.normals``), turned to face ``up``'s
    side of the cloud (towards the camera above the tote).  The approach is the negated normal, tilted
    by a random angle up to 20 deg, and kept within ``max_tilt_deg`` of straight down.  The TCP
    goes ``depth`` along the approach beyond the point (a bite into the object).

    Parameters
    ----------
    segment : (N, 3) points
        World frame.
    n : int
    rng : None, int or Generator
    gripper : str or GripperSpec
        Used for nothing but validation today (hands are gripper-agnostic poses).
    max_tilt_deg : float
        Largest angle between the approach and ``-up``.
    depth_range : (float, float)
        Bite beyond the surface point (m).
    up : (3,) float

    Returns
    -------
    (n', 4, 4) float
        n' <= n: candidates beyond the tilt limit are dropped.
    """
    from ..cloud.normals import estimate_normals

    get_gripper(gripper)
    pts = as_points(segment)
    g = as_rng(rng)
    u = np.asarray(up, dtype=np.float64)
    u /= np.linalg.norm(u)
    normals, _ = estimate_normals(pts, k=min(20, len(pts)), viewpoint=None, orient_to=u)
    ok = np.isfinite(normals).all(axis=1)
    idx = np.flatnonzero(ok)
    if not idx.size:
        return np.zeros((0, 4, 4))
    pick = idx[g.integers(0, idx.size, n)]
    p, nrm = pts[pick], normals[pick]
    noise = g.normal(scale=np.radians(10.0), size=(n, 3))
    approach = -nrm + np.cross(noise, -nrm)
    approach /= np.linalg.norm(approach, axis=1, keepdims=True)
    keep = approach @ -u >= np.cos(np.radians(max_tilt_deg))
    approach, p = approach[keep], p[keep]
    m = len(p)
    hint = g.normal(size=(m, 3))
    R = frame_from_approach(approach, hint)
    depth = g.uniform(depth_range[0], depth_range[1], m)
    return pose_from_rt(R, p + depth[:, None] * approach)


def height_grid(
    points: PointsLike,
    center_xy: Sequence[float],
    *,
    shape: tuple[int, int] = (56, 56),
    cell: float = 0.01,
    roll: float = 0.0,
    floor_z: float = 0.0,
) -> np.ndarray:
    """Top-down height image: the highest point per cell above ``floor_z``, 0 where empty.

    Parameters
    ----------
    points : (N, 3) float
        World frame, z up.
    center_xy : (2,) float
        Grid centre (m).
    shape : (int, int)
        Rows (along the grid's y) and columns (along its x); haf_grasping uses 56 x 56.
    cell : float
        Cell size (m); HAF uses 1 cm.
    roll : float
        Rotation of the grid's x axis from world +x (rad).
    floor_z : float
        Heights are measured from here; cells with no point or only points below are 0.

    Returns
    -------
    (rows, cols) float
        Heights in metres, >= 0.

    References
    ----------
    Thesis section 3.1.1 (HAF height grid).
    """
    pts = as_points(points)
    rows, cols = shape
    c, s = np.cos(roll), np.sin(roll)
    d = pts[:, :2] - np.asarray(center_xy, dtype=np.float64)
    gx = c * d[:, 0] + s * d[:, 1]
    gy = -s * d[:, 0] + c * d[:, 1]
    ix = np.floor(gx / cell + cols / 2).astype(np.int64)
    iy = np.floor(gy / cell + rows / 2).astype(np.int64)
    inside = (ix >= 0) & (ix < cols) & (iy >= 0) & (iy < rows)
    grid = np.zeros(rows * cols)
    np.maximum.at(grid, iy[inside] * cols + ix[inside], np.maximum(pts[inside, 2] - floor_z, 0.0))
    return grid.reshape(rows, cols)
