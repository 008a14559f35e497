"""The simulated pick step shared by the tote-emptying and stow experiments.

:func:`execute_pick` takes a policy's best grasp, finds which item that grasp actually touches
(:func:`touched_item`), judges grasp-and-lift with the outcome model under robot imprecision and
says whether the item was lifted.  The rest are the per-run helpers both protocols use: item
draws, random streams, and the robot's memory of failed attempts.

References
----------
Thesis sections 4.1.3 and 5.3 (robot imprecision).
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ..grasp import Grasps
from .policies import gripper_of

__all__ = ["touched_item", "PickRecord", "execute_pick", "failure_memory", "forget_last", "draw_items", "run_rngs",
           "seed_of"]


def touched_item(scene: Any, frame: Any, pose: np.ndarray, *, search_radius: float = 0.03) -> int | None:
    """Index in ``scene.items`` of the item a grasp pose touches, or None (tote / nothing).

    A ray from 5 cm behind the tool centre point along the approach is cast through the scene; the
    first item it hits is the target.  When it hits only the tote or nothing, the labelled point of
    the rendered cloud nearest the tool centre point within ``search_radius`` decides.

    Parameters
    ----------
    scene : graspkit.scene.Scene
    frame : graspkit.scene.Render
    pose : (4, 4) float
        Tool pose in the world frame.
    search_radius : float
        Fallback radius (m).
    """
    from ..evaluate.world import ray_intersector

    mesh, face_labels = scene.combined()
    if hasattr(scene, "cached"):
        engine = scene.cached("ray_engine_combined", lambda: ray_intersector(mesh))
    else:
        engine = ray_intersector(mesh)
    pos, approach = pose[:3, 3], pose[:3, 2]
    origin = pos - 0.05 * approach
    tri = np.asarray(engine.intersects_first(origin[None], approach[None]), dtype=np.int64)[0]
    by_label = {it.label: j for j, it in enumerate(scene.items)}
    if tri >= 0 and int(face_labels[tri]) in by_label:
        return by_label[int(face_labels[tri])]
    pts = frame.cloud.points.reshape(-1, 3)
    lab = frame.cloud.fields["label"].reshape(-1)
    ok = np.isfinite(pts).all(axis=1) & (lab > 0)
    if not ok.any():
        return None
    d = np.linalg.norm(np.where(ok[:, None], pts, np.inf) - pos, axis=1)
    j = int(np.argmin(d))
    if d[j] > search_radius or int(lab[j]) not in by_label:
        return None
    return by_label[int(lab[j])]


@dataclass
class PickRecord:
    """One pick attempt of a tote-emptying or stow run."""

    run: int
    attempt: int
    n_left: int
    success: bool
    reason: str
    detail: str
    item: str
    gripper: str
    source: str
    planner_s: float
    robot_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def execute_pick(scene: Any, frame: Any, grasps: Grasps, *, rng: np.random.Generator,
                 imprecision: Any = None, params: Any = None) -> tuple[bool, int | None, str, str, str]:
    """Judge a policy's best grasp on the item it touches.

    Returns
    -------
    success : bool
    index : int or None
        ``scene.items`` index of the touched item.
    reason, detail : str
        Thesis failure category and the model's detail ("" on success).
    gripper : str
    """
    from ..evaluate import reasons as R
    from ..evaluate.outcome import OutcomeParams, evaluate_poses
    from ..evaluate.imprecision import ImprecisionParams, perturb_poses
    from ..evaluate.world import make_world

    imprecision = ImprecisionParams() if imprecision is None else imprecision
    params = params or OutcomeParams()
    best = grasps.poses[0]
    gripper = gripper_of(grasps, 0)
    idx = touched_item(scene, frame, best)
    if idx is None:
        return False, None, R.NOT_FEASIBLE, "the grasp touches no item (tote or empty space)", gripper
    executed = perturb_poses(best, imprecision, rng) if imprecision.enabled else best.copy()
    world = make_world(scene=scene, item_index=idx, label_radius=params.label_radius)
    out = evaluate_poses(world, np.stack([best, executed]), gripper, params)
    nominal, done = out.outcome(0), out.outcome(1)
    if done.success:
        return True, idx, "", "", gripper
    if nominal.success:
        return False, idx, R.IMPRECISION, f"executed pose fails: {done.detail}", gripper
    return False, idx, nominal.reason, nominal.detail, gripper


def failure_memory(grasps: Grasps, info: Mapping[str, Any], gripper: str) -> dict[str, Any]:
    """What the robot remembers of a failed attempt: the spot, the gripper, the item and strategy tried.

    ``last`` is True while it is the most recent attempt (cleared after a success).
    """
    return {"position": grasps.positions[0].copy(), "gripper": gripper, "label": info.get("item_hint"),
            "strategy": info.get("strategy") or f"{grasps.method}+{gripper}", "last": True}


def forget_last(exclude: list[Any]) -> None:
    for e in exclude:
        if isinstance(e, dict):
            e["last"] = False


def draw_items(n: int, rng: np.random.Generator, pool: str | Sequence[str] = "graspable") -> list[str]:
    """``n`` distinct catalog items: from the graspable ones (not in thesis Table 4.6), all, or a list."""
    from ..scene import load_catalog

    if isinstance(pool, str):
        cat = load_catalog()
        if pool == "graspable":
            names = sorted(k for k, s in cat.items() if s.graspable)
        elif pool == "all":
            names = sorted(cat)
        else:
            raise InvalidParameterError(f"pool must be 'graspable', 'all' or a list of names, got {pool!r}")
    else:
        names = list(pool)
    if not 1 <= n <= len(names):
        raise InvalidParameterError(f"n_items must be in [1, {len(names)}] for this pool, got {n}")
    return [names[i] for i in rng.choice(len(names), size=n, replace=False)]


def run_rngs(seed: int, run: int, name: str) -> tuple[np.random.Generator, np.random.Generator]:
    """(scene stream, per-attempt stream): scenes depend on (seed, run) only, so all policies see the same totes."""
    scene_rng = np.random.default_rng(np.random.SeedSequence([seed, run, 7]))
    attempt_rng = np.random.default_rng(np.random.SeedSequence([seed, run, zlib.crc32(name.encode())]))
    return scene_rng, attempt_rng


def seed_of(rng: None | int | np.random.Generator) -> int:
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(0, 2**31 - 1))
    if rng is None:
        return int(np.random.SeedSequence().entropy % (2**31 - 1))
    return int(rng)
