"""Figures of Baxter and the free-wrist UR5 side by side on the same tote grasps (matplotlib).

Each robot is shown with its best condition: Baxter's thesis mount with the general roll
compensation (:func:`~graspkit.robot.roll.compensate_roll`), the UR5 as planned.

References
----------
Thesis section 5.3 (Figure 5.1), chapter 6 (a wrist that can take any rotation).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .plot import _plt, draw_reach_cells, save_figure
from .study import StudyResult

__all__ = ["COMPARE_CONDITION", "compare_panels", "plot_compare_map", "plot_compare_by_roll", "plot_ur_cell"]

#: The condition shown for each kind of result: Baxter compensated, the UR as planned.
COMPARE_CONDITION = {"baxter": "thesis_general", "ur": "free_wrist"}


def compare_panels(results: Sequence[StudyResult]) -> list[tuple[StudyResult, str, str]]:
    """``(result, condition, label)`` per robot arm, in the order given."""
    out = []
    for r in results:
        if r.arm in ("left", "right"):
            cond = COMPARE_CONDITION["baxter"] if COMPARE_CONDITION["baxter"] in r.reachable else next(iter(r.reachable))
            out.append((r, cond, f"Baxter {r.arm} arm ({r.gripper})\n{cond}"))
        else:
            out.append((r, COMPARE_CONDITION["ur"], f"{r.arm.upper()} ({r.gripper}), free wrist\nas planned"))
    return out


def plot_compare_map(results: Sequence[StudyResult], path: str | Path) -> Path:
    """Per tote cell, the fraction of rolls reachable: one panel per robot arm, robot below each panel."""
    plt = _plt()
    panels = compare_panels(results)
    fig, axes = plt.subplots(1, len(panels), figsize=(3.0 * len(panels) + 1.4, 4.3), squeeze=False,
                             constrained_layout=True)
    im = None
    for ax, (r, cond, label) in zip(axes[0], panels):
        im = draw_reach_cells(ax, r, cond)
        ax.set_xticks([-0.15, 0.0, 0.15])
        ax.set_yticks([-0.25, 0.0, 0.25])
        ax.set_xlabel("tote y (m, robot's left to the left)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{label}\n{100 * r.fraction(cond):.1f} % reachable", fontsize=8)
    axes[0][0].set_ylabel("tote x (m, away from the robot)\nfar half above the dotted line", fontsize=8)
    cb = fig.colorbar(im, ax=axes, shrink=0.8, location="right")
    cb.set_label("fraction of rolls reachable", fontsize=8)
    fig.suptitle("Top-down grasps over the ARC'17 tote at every roll: Baxter against the free-wrist UR5", fontsize=10)
    return save_figure(fig, path)


def plot_compare_by_roll(results: Sequence[StudyResult], path: str | Path) -> Path:
    """Fraction of tote positions reachable against the planned tool heading, one line per robot arm.

    Baxter's compensated grasps are plotted at their *planned* heading (before the 180 degree turn);
    its uncompensated grasps (thesis mount, as planned) are drawn faint for contrast.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.6, 3.8), constrained_layout=True)
    styles = [("o", "-", 2.8), ("s", "--", 2.0), ("^", ":", 1.6), ("D", "-.", 1.4)]
    for k, (r, cond, label) in enumerate(compare_panels(results)):
        deg = np.degrees(r.rolls)
        marker, ls, lw = styles[k % len(styles)]
        line, = ax.plot(deg, 100 * r.reachable[cond].mean(axis=0), marker=marker, ms=4, ls=ls, lw=lw,
                        label=f"{label.replace(chr(10), ', ')}: {100 * r.fraction(cond):.1f} %")
        if "thesis" in r.reachable and cond != "thesis":  # Baxter as planned, for contrast
            ax.plot(deg, 100 * r.reachable["thesis"].mean(axis=0), color=line.get_color(), lw=0.9, alpha=0.45,
                    label=f"Baxter {r.arm} arm, thesis mount as planned: {100 * r.fraction('thesis'):.1f} %")
    ax.axhline(95.0, color="grey", lw=0.8, ls="--", label="goal: 95 % at any roll")
    ax.set_xlabel("planned tool heading (deg, tool x in the tote frame)")
    ax.set_ylabel("tote positions reachable (%)")
    ax.set_xticks(np.arange(0, 361, 45))
    ax.set_xlim(-5, 365)
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.set_title("Same top-down tote grasps, every roll", fontsize=9)
    return save_figure(fig, path)


def plot_ur_cell(path: str | Path, robot: str = "ur5", targets_local: np.ndarray | None = None) -> Path:
    """The UR5 with the ``wide`` gripper in its work cell, reaching top-down grasps in the tote.

    One panel per target (tote frame, m): the arm's collision meshes at the IK solution, the tool's
    collision boxes (palm, fingers), the pedestal, the tote outline and the tool frame (x red,
    y green, z blue).
    """
    plt = _plt()
    import trimesh
    import yourdfpy
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from .arms import robot_workcell
    from .plot import _shaded
    from .ur import PEDESTAL_SIZE, UR_JOINTS, load_ur, solve_ur_ik, ur_description_paths
    from ..transforms import pose_from_rt, rot_x, rot_z

    a = load_ur(robot)
    wc = robot_workcell(robot)
    urdf, _, pkg = ur_description_paths(robot)

    def handler(fname: str) -> str:
        return str(pkg / fname[len("package://"):]) if fname.startswith("package://") else fname

    model = yourdfpy.URDF.load(str(urdf), filename_handler=handler, load_meshes=False, build_scene_graph=True,
                               load_collision_meshes=True, build_collision_scene_graph=True)
    if targets_local is None:
        targets_local = np.array([[-0.20, 0.12, 0.05, 30.0], [0.22, -0.12, 0.05, 135.0]])
    fig = plt.figure(figsize=(11, 5.4), constrained_layout=True)
    for k, (x, y, z, yaw) in enumerate(np.asarray(targets_local, dtype=np.float64)):
        target = wc.tote2base @ pose_from_rt(rot_z(np.radians(yaw)) @ rot_x(np.pi), np.array([x, y, z]))
        res = solve_ur_ik(target, a)
        model.update_cfg(dict(zip(UR_JOINTS, map(float, res.q))))
        scene = model.collision_scene
        tris = []
        for node in scene.graph.nodes_geometry:
            T, gname = scene.graph[node]
            geom = scene.geometry[gname]
            if isinstance(geom, trimesh.Trimesh) and len(geom.vertices) >= 4 and not node.startswith("ee_link"):
                m = geom.copy()
                m.apply_transform(T)
                tris.append(m.vertices[m.faces])
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.add_collection3d(_shaded(Poly3DCollection, np.concatenate(tris), (0.72, 0.72, 0.76), 0.5))
        flange = a.fk(res.q, a.flange_frame)
        for name, size, centre in a.mount.body_boxes():
            box = trimesh.creation.box(extents=size)
            box.apply_translation(centre)
            box.apply_transform(flange)
            ax.add_collection3d(_shaded(Poly3DCollection, box.vertices[box.faces], (0.1, 0.7, 0.85), 0.9))
        ped = trimesh.creation.box(extents=(PEDESTAL_SIZE[0], PEDESTAL_SIZE[1], 0.58))  # drawn to the axes floor
        ped.apply_translation([0.0, 0.0, -0.295])
        ax.add_collection3d(_shaded(Poly3DCollection, ped.vertices[ped.faces], (0.55, 0.45, 0.35), 0.35))
        sx, sy, sz = wc.tote_inner_size
        c = np.array([[-sx / 2, -sy / 2], [sx / 2, -sy / 2], [sx / 2, sy / 2], [-sx / 2, sy / 2], [-sx / 2, -sy / 2]])
        for zz in (0.0, sz):
            pts = np.c_[c, np.full(5, zz)] @ wc.tote2base[:3, :3].T + wc.tote2base[:3, 3]
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color="saddlebrown", lw=1.2)
        for cx, cy in c[:4]:  # the tote's vertical edges
            pts = np.array([[cx, cy, 0.0], [cx, cy, sz]]) @ wc.tote2base[:3, :3].T + wc.tote2base[:3, 3]
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color="saddlebrown", lw=1.2)
        T = a.fk(res.q)
        for i, col in enumerate(("r", "g", "b")):
            ax.plot(*np.c_[T[:3, 3], T[:3, 3] + 0.1 * T[:3, i]], color=col, lw=2)
        ax.set_xlim(-0.25, 0.95)
        ax.set_ylim(-0.6, 0.6)
        ax.set_zlim(-0.6, 0.6)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=20, azim=-125)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        q_deg = ", ".join(f"{v:.0f}" for v in np.degrees(res.q))
        ax.set_title(f"tote ({x:+.2f}, {y:+.2f}) m, roll {yaw:.0f} deg: IK {'ok' if res.success else 'failed'}\n"
                     f"q = [{q_deg}] deg", fontsize=9)
    fig.suptitle(f"{robot.upper()} with the wide gripper ({a.mount.tool_length * 100:.0f} cm from the flange), "
                 "tote centre 0.575 m in front, rim level with the base", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
