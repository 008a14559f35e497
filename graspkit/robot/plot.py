"""Figures of the robot package: the tool mounts and the reachability study (matplotlib).

References
----------
Thesis section 3.2.2 (Figures 3.11-3.13), 5.3 (Figure 5.1).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .study import StudyResult

__all__ = ["plot_reach_map", "plot_reach_by_roll", "plot_mounts"]

_TITLES = {
    "stock": "stock mount\n(roll = W2)",
    "thesis": "thesis mount\nno compensation",
    "thesis_alg1": "thesis mount\nAlgorithm 1 (as written)",
    "thesis_alg1_rotation": "thesis mount\nAlgorithm 1 (rotation angle)",
    "thesis_general": "thesis mount\ngeneral compensation",
    "thesis_general_ik": "thesis mount\ngeneral + IK choice",
}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (folders created, 110 dpi), close it, return the path."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_reach_cells(ax: Any, r: StudyResult, cond: str) -> Any:
    """One reach map panel: per tote cell the fraction of rolls reachable under ``cond``, the tote's
    outline and its middle line; the robot stands below (base x up, base y to the left).  Returns
    the image, for a colour bar."""
    sx, sy, _ = r.tote_inner_size
    xs = np.unique(np.round(r.local[:, 0], 6))
    ys = np.unique(np.round(r.local[:, 1], 6))
    grid = np.full((len(xs), len(ys)), np.nan)
    grid[np.searchsorted(xs, np.round(r.local[:, 0], 6)), np.searchsorted(ys, np.round(r.local[:, 1], 6))] = \
        r.reachable[cond].mean(axis=1)
    dx = xs[1] - xs[0] if len(xs) > 1 else 0.05
    dy = ys[1] - ys[0] if len(ys) > 1 else 0.05
    im = ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="equal",
                   extent=(ys[0] - dy / 2, ys[-1] + dy / 2, xs[0] - dx / 2, xs[-1] + dx / 2))
    ax.plot([-sy / 2, sy / 2, sy / 2, -sy / 2, -sy / 2], [-sx / 2, -sx / 2, sx / 2, sx / 2, -sx / 2], "k-", lw=1.5)
    ax.axhline(0.0, color="k", lw=0.6, ls=":")
    ax.set_xlim(sy / 2 + 0.02, -sy / 2 - 0.02)
    ax.set_ylim(-sx / 2 - 0.02, sx / 2 + 0.02)
    return im


def plot_reach_map(results: Sequence[StudyResult], path: str | Path) -> Path:
    """Figure 5.1 in spirit: per tote cell, the fraction of rolls Baxter can reach.

    One row per arm, one column per condition; the robot stands below each panel, looking up.
    """
    plt = _plt()
    conds = list(results[0].reachable)
    fig, axes = plt.subplots(len(results), len(conds), figsize=(2.6 * len(conds), 3.3 * len(results)),
                             squeeze=False, constrained_layout=True)
    im = None
    for r, row in zip(results, axes):
        sx, sy, _ = r.tote_inner_size
        for ax, cond in zip(row, conds):
            im = draw_reach_cells(ax, r, cond)
            ax.set_title(f"{_TITLES.get(cond, cond)}\n{100 * r.fraction(cond):.0f} % reachable", fontsize=8)
            ax.set_xticks(np.round(np.linspace(-0.15, 0.15, 3) if sy < 0.5 else np.linspace(-0.2, 0.2, 3), 2))
            ax.set_yticks(np.round(np.arange(-0.3, 0.31, 0.1), 1) if sx >= 0.5 else np.round(np.linspace(-sx / 2, sx / 2, 5), 2))
            ax.tick_params(labelsize=7)
            for sp in ax.spines.values():
                sp.set_visible(False)
        row[0].set_ylabel(f"{r.arm} arm ({r.gripper})\ntote x (m, away from the robot;\nfar half above the dotted line)",
                          fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("tote y (m, + = robot's left)", fontsize=8)
    cb = fig.colorbar(im, ax=axes, shrink=0.6, location="right")
    cb.set_label("fraction of rolls reachable (top-down grasps)", fontsize=8)
    fig.suptitle("Reachability of top-down grasps over the ARC'17 tote (robot below each panel)", fontsize=10)
    return save_figure(fig, path)


def plot_reach_by_roll(results: Sequence[StudyResult], path: str | Path) -> Path:
    """Fraction of tote positions reachable against the planned tool heading, per condition."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 3.4), squeeze=False,
                             constrained_layout=True)
    for r, ax in zip(results, axes[0]):
        deg = np.degrees(r.rolls)
        for cond, ok in r.reachable.items():
            ax.plot(deg, 100 * ok.mean(axis=0), marker="o", ms=3, label=cond)
        ax.set_xlabel("planned tool heading (deg, tool x in the base frame)")
        ax.set_ylabel("tote positions reachable (%)")
        ax.set_title(f"{r.arm} arm ({r.gripper})", fontsize=9)
        ax.set_xticks(np.arange(0, 361, 45))
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="lower left")
    return save_figure(fig, path)


def _robot_hulls(arm: str, q: np.ndarray, skip_prefixes: tuple[str, ...]) -> list[np.ndarray]:
    """Convex hulls (world triangles) of the URDF's visual meshes at the arm configuration ``q``."""
    import trimesh

    from .baxter import JOINT_SUFFIXES, TUCK_Q, baxter_description_paths, require_robot_extra

    yourdfpy = require_robot_extra("yourdfpy")

    urdf, _, pkg = baxter_description_paths()

    def handler(fname: str) -> str:
        return str(pkg / fname[len("package://"):]) if fname.startswith("package://") else fname

    robot = yourdfpy.URDF.load(str(urdf), filename_handler=handler, load_meshes=True, build_scene_graph=True)
    other = "right" if arm == "left" else "left"
    cfg = {f"{arm}_{s}": float(v) for s, v in zip(JOINT_SUFFIXES, q)}
    cfg.update({f"{other}_{s}": float(v) for s, v in zip(JOINT_SUFFIXES, TUCK_Q[other])})
    robot.update_cfg(cfg)
    scene = robot.scene
    tris = []
    for node in scene.graph.nodes_geometry:
        T, gname = scene.graph[node]
        if any(node.startswith(p) or gname.startswith(p) for p in skip_prefixes):
            continue
        geom = scene.geometry[gname]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.vertices) < 4:
            continue
        try:
            hull = geom.convex_hull
        except Exception:  # degenerate (flat) meshes: skip
            continue
        hull.apply_transform(T)
        tris.append(hull.vertices[hull.faces])
    return tris


def _shaded(cls: Any, tris: np.ndarray, rgb: tuple[float, float, float], alpha: float) -> Any:
    """A triangle collection lit by a fixed light (per-face Lambert shading)."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    light = np.array([-0.4, -0.5, 0.77])
    k = 0.45 + 0.55 * np.abs(n @ light)
    colors = np.c_[np.clip(np.outer(k, rgb), 0, 1), np.full(len(k), alpha)]
    try:
        return cls(tris, facecolors=colors, edgecolors=colors, linewidths=0.0, axlim_clip=True)
    except TypeError:  # matplotlib < 3.10 has no clipping to the axes box
        return cls(tris, facecolors=colors, edgecolors=colors, linewidths=0.0)


def plot_mounts(path: str | Path, arm: str = "left", target: np.ndarray | None = None) -> Path:
    """Baxter with the stock and the thesis tool mount reaching the same top-down grasp.

    The tool is drawn as a cylinder from its mount to its centre point, with the tool frame
    (x red, y green, z blue) and the W1 (orange) and W2 (purple) joint axes.
    """
    plt = _plt()
    import trimesh
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from .baxter import load_arm
    from .ik import IKParams, solve_ik
    from .workcell import load_workcell
    from ..transforms import pose_from_rt, rot_x, rot_z

    wc = load_workcell()
    if target is None:
        target = pose_from_rt(rot_z(np.radians(90.0 if arm == "left" else -90.0)) @ rot_x(np.pi),
                              wc.tote2base[:3, 3] + [0.0, 0.0, 0.05])
    prefix = "l_gripper" if arm == "left" else "r_gripper"
    skip = (prefix, f"{arm}_gripper_base", f"{arm}_gripper", "pedestal")
    fig = plt.figure(figsize=(11, 5.4), constrained_layout=True)
    for k, kind in enumerate(("stock", "thesis")):
        a = load_arm(arm, kind)
        # show the thesis mount with W2 near zero, where its tool z is parallel to the W1 axis
        lo, hi = a.lower.copy(), a.upper.copy()
        if kind == "thesis":
            lo[6], hi[6] = -0.05, 0.05
        res = solve_ik(target, a, lower=lo, upper=hi, params=IKParams(n_random_seeds=4))
        if not res.success:
            res = solve_ik(target, a)
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        tris = _robot_hulls(arm, res.q, skip)
        ax.add_collection3d(_shaded(Poly3DCollection, np.concatenate(tris), (0.72, 0.72, 0.76), 0.45))
        # tote outline
        sx, sy, sz = wc.tote_inner_size
        c = np.array([[-sx / 2, -sy / 2], [sx / 2, -sy / 2], [sx / 2, sy / 2], [-sx / 2, sy / 2], [-sx / 2, -sy / 2]])
        for z in (0.0, sz):
            pts = np.c_[c, np.full(5, z)] @ wc.tote2base[:3, :3].T + wc.tote2base[:3, 3]
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color="saddlebrown", lw=1)
        # tool
        T = a.fk(res.q)
        mount = T.copy()
        mount[:3, 3] -= T[:3, 2] * a.mount.tool_length
        cyl = trimesh.creation.cylinder(radius=a.mount.tool_radius * 0.6, height=a.mount.tool_length, sections=16)
        cyl.apply_translation([0, 0, a.mount.tool_length / 2])
        cyl.apply_transform(mount)
        ax.add_collection3d(_shaded(Poly3DCollection, cyl.vertices[cyl.faces], (0.1, 0.7, 0.85), 0.95))
        L = 0.12
        for i, col in enumerate(("r", "g", "b")):
            e = T[:3, 3] + L * T[:3, i]
            ax.plot(*np.c_[T[:3, 3], e], color=col, lw=2)
        for name, col in ((f"{arm}_lower_forearm", "tab:orange"), (f"{arm}_wrist", "tab:purple")):
            F = a.fk(res.q, name)
            ax.plot(*np.c_[F[:3, 3] - 0.2 * F[:3, 2], F[:3, 3] + 0.2 * F[:3, 2]], color=col, lw=3, zorder=10)
        c0 = target[:3, 3]
        ax.set_xlim(c0[0] - 0.4, c0[0] + 0.4)
        ax.set_ylim(c0[1] - 0.4, c0[1] + 0.4)
        ax.set_zlim(c0[2] - 0.1, c0[2] + 0.7)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=15, azim=-60 if arm == "left" else 60)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        q_deg = ", ".join(f"{v:.0f}" for v in np.degrees(res.q))
        title = ("stock mount: tool along W2 (purple)" if kind == "stock"
                 else "thesis mount: tool parallel to W1 (orange)")
        ax.set_title(f"{title}\nIK {'ok' if res.success else 'failed'}, q = [{q_deg}] deg", fontsize=9)
    fig.suptitle(f"Baxter {arm} arm, {a.mount.gripper} ({a.mount.tool_length * 100:.0f} cm), the same top-down grasp "
                 "in the tote", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
