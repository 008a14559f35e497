"""The CNA figure, in the manner of thesis Figure 3.9.

Left: the input cloud.  Right: the downsampled cloud, the extracted shape's points (violet),
surface normals (yellow), the shape's centroid (green), the central normals that became grasps
(purple) and the final grasp frames (tool x red, y green, z blue).

References
----------
Thesis section 3.1.3, Figure 3.9.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..cloud.types import PointsLike, as_points
from ..errors import MissingDependencyError
from ..grippers import GripperSpec, VACUUM

__all__ = ["plot"]


def plot(
    cloud: PointsLike,
    path: str | Path | None = None,
    *,
    gripper: str | GripperSpec | None = VACUUM,
    up: Any = (0.0, 0.0, 1.0),
    rng: None | int | np.random.Generator = None,
    top: int = 3,
    view: tuple[float, float] | None = None,
    **params: Any,
) -> Any:
    """Run CNA on ``cloud`` and draw its stages (thesis Fig. 3.9).

    Parameters
    ----------
    cloud : Cloud or (N, 3) array-like
        The item's segment, metres.
    path : str or Path, optional
        Where to write the figure (PNG, PDF, ... by extension).  None: only return it.
    gripper : str or GripperSpec, optional
        As for :func:`graspkit.cna.plan_cna` (None = vacuum).
    up : (3,) float
        Direction against gravity.
    rng : None, int or Generator
        Seed of the planner.
    top : int
        How many grasp frames to draw.
    view : (elev, azim) in degrees, optional
        Camera of both 3-D axes (matplotlib's default when None).
    **params
        CNA parameters (see :class:`graspkit.cna.CNAParams`).

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    Thesis section 3.1.3, Figure 3.9.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - depends on the installation
        raise MissingDependencyError("graspkit.cna.plot needs matplotlib: pip install 'graspkit[viz]'") from None
    from .pipeline import model_normals, run_cna

    raw = as_points(cloud)
    res = run_cna(cloud, gripper=gripper if gripper is not None else VACUUM, up=up, rng=rng, **params)
    pts = res.points
    extent = float(np.ptp(raw, axis=0).max()) or 0.05
    arrow = 0.12 * extent

    fig = plt.figure(figsize=(12, 6.4))
    ax0 = fig.add_subplot(1, 2, 1, projection="3d")
    ax1 = fig.add_subplot(1, 2, 2, projection="3d")
    ax1.computed_zorder = False  # draw in call order: the normals and grasp frames over the points
    step = max(1, len(raw) // 6000)
    shown = raw[::step]
    z_up = shown @ (np.asarray(up, float) / np.linalg.norm(up))
    ax0.scatter(*shown.T, c=z_up, cmap="viridis", s=2, depthshade=False)
    ax0.set_title(f"input cloud ({len(raw)} points)")

    ax1.scatter(*pts.T, c="0.75", s=2, depthshade=False, label=f"voxel grid ({len(pts)})")
    if res.shape is not None:
        inl = pts[res.shape.inliers]
        ax1.scatter(*inl.T, c="#c9a8f5", s=4, depthshade=False, label=f"{res.shape.kind} ({len(inl)})")
        sub = res.shape.inliers[:: max(1, len(res.shape.inliers) // 150)]
        nn = model_normals(res.shape, pts[sub])
        _segments(ax1, pts[sub], nn, 0.5 * arrow, color="#e6c200", lw=0.6, label="surface normals")
    if len(res.candidates):
        ok = res.accepted
        c_pts, c_n = pts[res.candidates], res.candidate_normals
        _segments(ax1, c_pts[ok], c_n[ok], arrow, color="#5b0fa8", lw=1.4, label="CNA normals (accepted)")
        if (~ok).any():
            _segments(ax1, c_pts[~ok], c_n[~ok], 0.6 * arrow, color="#ff7f7f", lw=0.6, label="rejected")
    tote = res.params.stow.tote
    if tote is not None:
        _walls(ax1, tote, np.asarray(up, float) / np.linalg.norm(up), raw)
    g = res.grasps
    frame = 2.5 * arrow  # grasp frames: large enough to read the approach and the roll
    for i in range(min(top, len(g))):
        pose = g.poses[i]
        o = pose[:3, 3]
        for j, (col, name) in enumerate((("r", "x (closing)"), ("g", "y"), ("b", "z (approach)"))):
            axis = pose[:3, j] * (frame * (1.6 if j == 2 else 1.0))
            start = o - axis if j == 2 else o  # tool z drawn arriving at the contact
            label = f"best grasp: tool {name}" if i == 0 else None
            ax1.plot(*np.stack([start, start + axis]).T, color=col, lw=4.0 if i == 0 else 2.0, label=label)
            if j == 2:
                ax1.quiver(*(start + 0.7 * axis), *(0.3 * axis), color=col, lw=4.0 if i == 0 else 2.0,
                           arrow_length_ratio=0.6)
    if res.centroid is not None:  # last, so it is not hidden under the points
        ax1.scatter(*res.centroid, c="#00c000", s=140, marker="o", edgecolors="k", depthshade=False,
                    label="shape centroid")
    title = f"CNA {res.params.mode} / {g.gripper}: "
    title += f"{len(g)} grasps" if len(g) else f"no grasp ({g.reason})"
    ax1.set_title(title, fontsize=10)
    if len(g) > 1:
        ax1.plot([], [], color="0.4", lw=2.0, label=f"next {min(top, len(g)) - 1} grasps (thinner)")
    for ax in (ax0, ax1):
        _equal_axes(ax, raw)
        if view is not None:
            ax.view_init(elev=view[0], azim=view[1])
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
    # The legend goes below the axes, never over the data.
    handles, labels = ax1.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 0.94))  # room for the titles (3-D axes clip them otherwise)
    if path is not None:
        fig.savefig(str(path), dpi=120)
    plt.close(fig)
    return fig


def _walls(ax: Any, tote: Any, up: np.ndarray, pts: np.ndarray) -> None:
    """Draw the tote's walls that come within 5 cm of the cloud, cut to the cloud's extent."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    east, north = tote.axes(up)
    o = np.asarray(tote.origin, float)
    half = {"east": tote.size[0] / 2, "north": tote.size[1] / 2}
    rel = pts - o
    e, n, h = rel @ east, rel @ north, rel @ up
    h_hi = min(float(h.max()) + 0.03, tote.size[2])
    quads = []
    for axis, other, coord, ocoord in (("east", north, e, n), ("north", east, n, e)):
        for sign in (1.0, -1.0):
            d = half[axis]
            if np.min(np.abs(sign * d - coord)) > 0.05:
                continue
            base = o + sign * d * (east if axis == "east" else north)
            lo, hi = float(ocoord.min()) - 0.02, float(ocoord.max()) + 0.02
            quads.append([base + lo * other, base + hi * other, base + hi * other + h_hi * up,
                          base + lo * other + h_hi * up])
    if quads:
        ax.add_collection3d(Poly3DCollection(quads, facecolor="#8fb3d9", alpha=0.25, edgecolor="#4a6f99"))


def _segments(ax: Any, starts: np.ndarray, dirs: np.ndarray, length: float, **kw: Any) -> None:
    if len(starts) == 0:
        return
    label = kw.pop("label", None)
    ends = starts + length * dirs
    xs = np.stack([starts[:, 0], ends[:, 0], np.full(len(starts), np.nan)], axis=1).ravel()
    ys = np.stack([starts[:, 1], ends[:, 1], np.full(len(starts), np.nan)], axis=1).ravel()
    zs = np.stack([starts[:, 2], ends[:, 2], np.full(len(starts), np.nan)], axis=1).ravel()
    ax.plot(xs, ys, zs, label=label, **kw)


def _equal_axes(ax: Any, pts: np.ndarray) -> None:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3) * 1.1
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
