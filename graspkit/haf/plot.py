"""HAF figure like thesis Figure 3.4.

Left: the height grid seen along the approach (the best grasp's roll, drawn in the cloud's
base axes), the outer search rectangle where the hand may go and the inner one searched for grasp
centres, the closing direction of that roll (long red line), the tested cells (red: SVM says
no, green: yes) and the returned grasps (closing segments, numbered best first).  Right: a 3D
view of the cloud with a green bar on every tested cell of that roll whose smoothed value is
positive, its height proportional to the score, and the chosen grasp frame (x red, y green,
z blue).  matplotlib is imported only here, when a figure is drawn.

References
----------
Thesis section 3.1.1, Figure 3.4.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MissingDependencyError

__all__ = ["plot_haf"]


def _mpl() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise MissingDependencyError("the HAF figure needs matplotlib: pip install graspkit[viz]") from exc
    return plt


def _outline(k: int) -> list[Any]:
    """A thin dark outline so the white grasp lines read on the light grid."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=3.0 if k else 4.5, foreground="0.2")]


def plot_haf(cloud: Any, path: str | Path | None = None, *, gripper: Any = "pincher", up: Any = (0.0, 0.0, 1.0),
             result: Any = None, max_points: int = 6000, **params: Any) -> Any:
    """Draw the HAF figure for ``cloud`` and write it to ``path`` (PNG, PDF, ...).

    Parameters
    ----------
    cloud : Cloud or (N, 3) float
    path : path or None
        Output file; ``None`` returns the figure without saving.
    gripper, up, **params
        As for :func:`graspkit.haf.plan_haf`.
    result : HAFResult, optional
        A result of :func:`graspkit.haf.run_haf` to draw instead of running HAF again.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..cloud.types import as_points
    from . import run_haf
    from .params import split_params

    plt = _mpl()
    pts = as_points(cloud)
    res = result if result is not None else run_haf(pts, gripper=gripper, up=up, **params)
    grid_p, det_p, _ = split_params({k: v for k, v in params.items() if k not in ("model", "features")})
    grids, grasps = res.grids, res.grasps
    R, H, W = grids.shape
    cell = grids.cell_size
    best_r = int(grasps.meta["cell"][0, 0]) if len(grasps) else 0
    theta = float(grids.rolls[best_r])

    fig = plt.figure(figsize=(13, 7))
    ax = fig.add_subplot(1, 2, 1)
    # the rolled grid drawn in base coordinates: every cell as a rotated square via pcolormesh
    ii, jj = np.meshgrid(np.arange(H + 1), np.arange(W + 1), indexing="ij")
    u = (ii - H / 2) * cell
    v = (jj - W / 2) * cell
    c, s = np.cos(theta), np.sin(theta)
    X, Y = u * c - v * s, u * s + v * c
    hmap = np.ma.masked_where(~grids.observed[best_r], grids.heights[best_r])
    mesh = ax.pcolormesh(X, Y, hmap, cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label="height above support (m)", shrink=0.8)
    sa = np.asarray(grid_p.search_area) / 2
    inner = sa - det_p.search_margin
    for half, style in ((sa, dict(fc=(0.4, 0.4, 0.4, 0.12), ec="0.35", lw=1.5, label="search area")),
                        (inner, dict(fc=(0.2, 0.2, 0.2, 0.18), ec="0.15", lw=1.2, ls="--",
                                     label="tested area (search area minus margin)"))):
        ax.add_patch(plt.Rectangle((-half[0], -half[1]), 2 * half[0], 2 * half[1], **style))
    L = 0.5 * min(H, W) * cell
    ax.plot([-L * c, L * c], [-L * s, L * s], color="red", lw=2.5, alpha=0.8,
            label=f"closing direction, roll {np.rad2deg(theta):.0f} deg")
    tr, ti, tj = np.nonzero(res.tested[best_r][None])
    xy = grids.base_coordinates(np.full(len(ti), best_r), ti, tj)
    good = res.smoothed[best_r, ti, tj] > det_p.min_score
    ax.scatter(xy[~good, 0], xy[~good, 1], s=2.5, c="red", alpha=0.6, linewidths=0, label="tested: no grasp")
    ax.scatter(xy[good, 0], xy[good, 1], s=9, c="lime", edgecolors="k", linewidths=0.3, label="tested: grasp")
    x0, y0 = grids.frame[:, 0], grids.frame[:, 1]
    for k in range(len(grasps)):
        p = grasps.positions[k] - grids.center
        q = np.array([p @ x0, p @ y0])
        d = np.array([grasps.closings[k] @ x0, grasps.closings[k] @ y0]) * 0.5 * grasps.widths[k]
        label = "best grasp (finger span)" if k == 0 else "other grasps" if k == 1 else None
        ax.plot([q[0] - d[0], q[0] + d[0]], [q[1] - d[1], q[1] + d[1]], color="white" if k else "magenta",
                lw=3 if k == 0 else 1.5, label=label, path_effects=_outline(k))
        ax.annotate(str(k), q, color="white", fontsize=8, ha="center", va="center")
    ax.set_aspect("equal")
    ax.set_xlim(-L * 1.05, L * 1.05)
    ax.set_ylim(-L * 1.05, L * 1.05)
    ax.set_xlabel("x0 (m, from search centre)")
    ax.set_ylabel("y0 (m)")
    title = f"HAF height grid, {grasps.gripper}: {len(grasps)} grasp(s)"
    if not len(grasps):
        title += f"\n{grasps.reason}"
    ax.set_title(title, fontsize=10)

    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    sub = pts if len(pts) <= max_points else pts[np.linspace(0, len(pts) - 1, max_points).astype(int)]
    ax3.scatter(sub[:, 0], sub[:, 1], sub[:, 2], s=0.5, c=sub @ (-grids.approach), cmap="Greys", alpha=0.5)
    score = res.smoothed[best_r, ti, tj]
    if good.any():
        top = grids.cell_points(np.full(good.sum(), best_r), ti[good], tj[good], grids.heights[best_r, ti[good], tj[good]])
        bar = 0.05 * score[good] / max(score[good].max(), 1e-9)
        tip = top - bar[:, None] * grids.approach
        for n, (a, b) in enumerate(zip(top, tip)):  # one line per bar (drawing, not a hot path)
            ax3.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color="green", lw=1.2,
                     label="score of a tested cell (bar length)" if n == 0 else None)
    if len(grasps):
        P, Rm = grasps.positions[0], grasps.poses[0, :3, :3]
        for axis, col, name in zip(range(3), ("red", "green", "blue"), ("x (closing)", "y", "z (approach)")):
            e = P + 0.05 * Rm[:, axis]
            ax3.plot([P[0], e[0]], [P[1], e[1]], [P[2], e[2]], color=col, lw=3, label=f"best grasp: tool {name}")
    lo, hi = sub.min(axis=0), sub.max(axis=0)
    if good.any():  # bars may stand on empty cells (height 0 = the support plane)
        lo, hi = np.minimum(lo, np.minimum(top, tip).min(axis=0)), np.maximum(hi, np.maximum(top, tip).max(axis=0))
    mid, rad = (lo + hi) / 2, max((hi - lo).max() / 2, 0.05)
    ax3.set_xlim(mid[0] - rad, mid[0] + rad)
    ax3.set_ylim(mid[1] - rad, mid[1] + rad)
    ax3.set_zlim(mid[2] - rad, mid[2] + rad)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.set_title("scores of the tested cells and the best grasp frame", fontsize=10)
    # One legend for both panels, below them (never over the data).
    handles, labels = [], []
    for a in (ax, ax3):
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 0.95))
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
