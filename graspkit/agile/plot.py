"""AGILE figure in the spirit of thesis Figure 4.3c: the cloud with the ranked hands.

Left: a 3D view of the cloud (grey) with the best 20 hands drawn as two-finger outlines coloured
by score (colour bar), handle representatives thick, and the best grasp's frame (x red, y green,
z blue).  Right: the best hand's grasp image (occupancy and the friction-cone
channels as RGB).  matplotlib is imported only here, when a figure is drawn.

References
----------
Thesis section 3.1.2, Figs. 3.5-3.6 and Fig. 4.3c.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MissingDependencyError

__all__ = ["plot_agile", "hand_outline"]


def _mpl() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise MissingDependencyError("the AGILE figure needs matplotlib: pip install graspkit[viz]") from exc
    return plt


def hand_outline(pose: np.ndarray, opening: float, length: float) -> np.ndarray:
    """(6, 3) polyline of a two-finger hand: fingertip, finger base, base, base, finger, tip (m)."""
    h = opening / 2
    loc = np.array([[-h, 0, 0], [-h, 0, -length], [0, 0, -length], [h, 0, -length], [h, 0, -length], [h, 0, 0]])
    return loc @ pose[:3, :3].T + pose[:3, 3]


def plot_agile(cloud: Any, path: str | Path | None = None, *, gripper: Any = "pincher", up: Any = (0.0, 0.0, 1.0),
               rng: Any = None, result: Any = None, max_hands: int = 20, max_points: int = 6000,
               **params: Any) -> Any:
    """Draw the AGILE result on ``cloud`` and write it to ``path`` (PNG) if given.

    Parameters
    ----------
    cloud : Cloud or (N, 3) float
    path : path, optional
    gripper, up, rng, **params
        As :func:`graspkit.agile.plan_agile` (ignored when ``result`` is given).
    result : AgileResult, optional
        A result of :func:`graspkit.agile.run_agile` to draw instead of planning.
    max_hands : int
        Hands drawn: the best ``max_hands``, coloured by score (a colour bar gives the scale).
    max_points : int
        Cloud points drawn (a seeded random subset).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from . import run_agile
    from .descriptors import grasp_images

    plt = _mpl()
    res = result if result is not None else run_agile(cloud, gripper=gripper, up=up, rng=rng, **params)
    pts = res.search.points
    if len(pts) > max_points:
        pts = pts[np.random.default_rng(0).choice(len(pts), max_points, replace=False)]
    g = res.grasps
    geo = res.search.hands.geometry
    fig = plt.figure(figsize=(12, 6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=1, c="0.6")
    # The best ``max_hands`` only, coloured by score (one colour bar), handles drawn thick.
    k_top = min(max_hands, len(g))
    cmap = plt.get_cmap("viridis")
    scores = np.asarray(g.scores[:k_top], dtype=float)
    lo_s, hi_s = (float(scores.min()), float(scores.max())) if k_top else (0.0, 1.0)
    norm = plt.Normalize(lo_s, hi_s if hi_s > lo_s else lo_s + 1e-9)
    for k in range(k_top)[::-1]:  # best last, on top
        line = hand_outline(g.poses[k], geo.opening, min(geo.length, 0.06))
        is_handle = int(g.meta["handle_id"][k]) >= 0
        ax.plot(*line.T, color=cmap(norm(scores[k])), lw=2.8 if is_handle else 1.0)
    ax.plot([], [], color="0.3", lw=2.8, label="handle representative (thick)")
    ax.plot([], [], color="0.3", lw=1.0, label="single hand")
    if len(g):
        o, r = g.poses[0, :3, 3], g.poses[0, :3, :3]
        for i, (c, name) in enumerate(zip("rgb", ("x (closing)", "y", "z (approach)"))):
            ax.plot(*np.stack([o, o + 0.03 * r[:, i]]).T, color=c, lw=2.5, label=f"best hand: tool {name}")
        sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        fig.colorbar(sm, ax=ax, shrink=0.7, pad=0.12, label="score (higher is better; handles > 1)")
    lo, hi = pts.min(0), pts.max(0)
    mid, span = (lo + hi) / 2, max(float((hi - lo).max()), 1e-3) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(mid[2] - span, mid[2] + span)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    n_h = int(g.info.get("n_handles", 0)) if len(g) else 0
    ax.set_title(f"AGILE, {g.gripper}: best {k_top} of {len(g)} hands, {n_h} handles", fontsize=10)
    ax2 = fig.add_subplot(1, 2, 2)
    if len(g):
        idx = np.flatnonzero(res.kept)
        best = int(np.argmax(np.isclose(res.search.hands.poses[idx], g.poses[0]).all((1, 2))))
        img = grasp_images(res.search.hands.take(idx[best:best + 1]))[0]
        ax2.imshow(np.moveaxis(img, 0, -1).clip(0, 1), interpolation="nearest")
        ax2.set_title("best hand's grasp image\n(R occupancy, G/B friction cone -x/+x)", fontsize=10)
        ax2.set_xlabel("across the closing direction")
        ax2.set_ylabel("from the fingertips back")
    else:
        ax2.text(0.5, 0.5, g.reason or "no grasp", ha="center", va="center", wrap=True)
        ax2.set_axis_off()
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
