"""The thesis's finding, measured: how many top-down grasps over the tote can Baxter reach?

A grid of top-down grasps (approach straight down) over the tote floor, at every roll in
``roll_step_deg`` steps, goes through :func:`~graspkit.robot.filter_reachable` under five
conditions:

* ``stock``: the tool along W2 at the gripper base (Baxter as shipped);
* ``thesis``: the perpendicular RobinLab mount, grasps as planned;
* ``thesis_alg1``: the same after Algorithm 1 exactly as written (Eq. 3.16's half angle);
* ``thesis_alg1_rotation``: Algorithm 1 on the full rotation angle;
* ``thesis_general``: after the general symmetric-gripper compensation (roll closest to tuck);
* ``thesis_general_ik``: the same, but the IK picks among the equivalent rolls.

References
----------
Thesis section 3.2.2 (Table 3.3), 3.2.3 (Algorithm 1), 5.3 (Figure 5.1: "the fully vertical
grasp [...] is not feasible in the further half of the bin").
"""

from __future__ import annotations

from dataclasses import dataclass, field
import numpy as np

from ..grasp import Grasps
from ..transforms import pose_from_rt, rot_x, rot_z
from ..workspace import ARC_TOTE
from .reach import REJECT_REASONS, ReachParams, filter_reachable
from .roll import compensate_roll
from .workcell import Workcell, load_workcell

__all__ = ["CONDITIONS", "StudyResult", "reach_study", "study_table"]

#: The study's conditions, in report order.
CONDITIONS = ("stock", "thesis", "thesis_alg1", "thesis_alg1_rotation", "thesis_general", "thesis_general_ik")


@dataclass
class StudyResult:
    """Outcome of :func:`reach_study` for one arm.

    Attributes
    ----------
    arm : str
    gripper : str
    positions : (N, 3) float
        Grid points in the base frame (m).
    local : (N, 3) float
        The same in the tote frame.
    rolls : (K,) float
        Planned tool headings (rad, the tool x axis's yaw in the base frame).
    reachable : dict of str to (N, K) bool
        Per condition.
    reasons : dict of str to (N, K) str
        Rejection reason per condition ("" when reachable).
    closing_kept : dict of str to (N, K) bool
        Whether the executed grasp closes along the planned line (same grasp for the Pincher).
    """

    arm: str
    gripper: str
    positions: np.ndarray
    local: np.ndarray
    rolls: np.ndarray
    reachable: dict = field(default_factory=dict)
    reasons: dict = field(default_factory=dict)
    closing_kept: dict = field(default_factory=dict)
    tote_inner_size: tuple = ARC_TOTE.inner_size

    def fraction(self, condition: str) -> float:
        """Fraction of all (position, roll) grasps reachable under ``condition``."""
        return float(self.reachable[condition].mean())

    def fraction_same_grasp(self, condition: str) -> float:
        """Fraction reachable *and* closing along the planned line."""
        return float((self.reachable[condition] & self.closing_kept[condition]).mean())

    def reason_counts(self, condition: str) -> dict[str, int]:
        r = self.reasons[condition]
        return {k: int((r == k).sum()) for k in REJECT_REASONS}

    def far_near(self, condition: str) -> tuple[float, float]:
        """Fractions reachable in the near and the far half of the tote (along its x axis)."""
        far = self.local[:, 0] > 0
        ok = self.reachable[condition]
        return float(ok[~far].mean()), float(ok[far].mean())


def _top_down_grid(positions: np.ndarray, rolls: np.ndarray) -> np.ndarray:
    R = rot_z(rolls) @ rot_x(np.pi)  # (K, 3, 3): z down, x at heading ``roll``
    P = pose_from_rt(R[None, :, :, :], positions[:, None, :])
    return P.reshape(-1, 4, 4)


def reach_study(
    arm: str = "left",
    *,
    workcell: Workcell | None = None,
    spacing: float = 0.05,
    height: float = 0.05,
    roll_step_deg: float = 15.0,
    params: ReachParams | None = None,
    conditions: tuple[str, ...] = CONDITIONS,
    rng: int = 0,
) -> StudyResult:
    """Run the reachability study for one arm.

    Parameters
    ----------
    arm : {"left", "right"}
        Left = Pincher (35 cm), right = vacuum (30 cm).
    workcell : Workcell, optional
        Default the bundled ARC'17 layout.
    spacing : float
        Grid step over the tote floor (m).
    height : float
        Height of the grasps above the tote floor (m).
    roll_step_deg : float
        Step of the planned tool headings (degrees).
    params : ReachParams, optional
        Reach-filter parameters.
    conditions : tuple of str
        Subset of :data:`CONDITIONS`.
    rng : int
        Seed of the IK's random restarts.

    Returns
    -------
    StudyResult

    References
    ----------
    Thesis section 5.3, Figure 5.1.
    """
    wc = workcell or load_workcell()
    pos = wc.tote_grid(spacing=spacing, height=height)
    local = (pos - wc.tote2base[:3, 3]) @ wc.tote2base[:3, :3]
    rolls = np.radians(np.arange(0.0, 360.0, roll_step_deg))
    poses = _top_down_grid(pos, rolls)
    gripper = "pincher" if arm == "left" else "vacuum"
    grasps = Grasps(poses, np.linspace(1.0, 0.0, len(poses)), gripper=gripper, method="grid")
    res = StudyResult(arm=arm, gripper=gripper, positions=pos, local=local, rolls=rolls,
                      tote_inner_size=wc.tote_inner_size)
    shape = (len(pos), len(rolls))
    for cond in conditions:
        mount = "stock" if cond == "stock" else "thesis"
        g = grasps
        if cond == "thesis_alg1":
            g = compensate_roll(grasps, arm, mount=mount, method="thesis")
        elif cond == "thesis_alg1_rotation":
            g = compensate_roll(grasps, arm, mount=mount, method="thesis", thesis_angle="rotation")
        elif cond == "thesis_general":
            g = compensate_roll(grasps, arm, mount=mount, method="general")
        elif cond == "thesis_general_ik":
            g = compensate_roll(grasps, arm, mount=mount, method="general", check_ik=True)
        kept, rejected = filter_reachable(g, arm, mount=mount, params=params, rng=rng)
        ok = np.zeros(len(g), dtype=bool)
        ok[kept.meta["source_index"]] = True
        why = np.full(len(g), "", dtype=object)
        why[rejected.meta["source_index"]] = rejected.meta["reject_reason"]
        # same grasp: closing line kept (sign free) for the Pincher, anything for suction
        dots = np.abs(np.sum(g.closings * grasps.closings, axis=1))
        same = np.ones(len(g), dtype=bool) if gripper == "vacuum" else dots > 1 - 1e-6
        res.reachable[cond] = ok.reshape(shape)
        res.reasons[cond] = why.astype(str).reshape(shape)
        res.closing_kept[cond] = same.reshape(shape)
    return res


def study_table(results: list[StudyResult]) -> str:
    """A Markdown table of the reachable fractions per arm and condition."""
    lines = ["| arm (tool) | condition | reachable | same grasp | near half | far half | W1 dead zone | no IK | self-collision |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        n = r.reachable[next(iter(r.reachable))].size
        for cond in r.reachable:
            near, far = r.far_near(cond)
            c = r.reason_counts(cond)
            lines.append(
                f"| {r.arm} ({r.gripper}) | {cond} | {100 * r.fraction(cond):.1f} % | "
                f"{100 * r.fraction_same_grasp(cond):.1f} % | {100 * near:.1f} % | {100 * far:.1f} % | "
                f"{100 * c['w1_dead_zone'] / n:.1f} % | {100 * c['no_ik'] / n:.1f} % | "
                f"{100 * c['self_collision'] / n:.1f} % |"
            )
    return "\n".join(lines)

