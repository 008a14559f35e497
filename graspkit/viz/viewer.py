"""A live 3D grasp viewer in the browser, served on localhost through ``viser`` (``graspkit[viz]``).

>>> from graspkit.viz.viewer import GraspViewer                       # doctest: +SKIP
>>> v = GraspViewer(graspkit.read_cloud("scene.pcd"), method="cna").start(port=8080)  # doctest: +SKIP

The page shows the cloud (evenly subsampled past ``max_points``), the grasps as gripper meshes
(see :mod:`graspkit.viz.export`), a slider for how many of the best grasps to draw, a colour bar
of the score (or of ``meta["p_success"]`` when the planner gives it), the pose, score, reasons
and ROS pose of a grasp clicked on, and a planner and gripper selector that re-plans.
"""

from __future__ import annotations

import json
import threading
from typing import Any

import numpy as np

from ..cloud.types import PointsLike, as_cloud
from ..errors import GraspkitError, InvalidParameterError
from ..grasp import Grasps
from ..grippers import GRIPPERS
from ..transforms import quat_wxyz_from_matrix
from .export import cloud_colors, gripper_mesh, score_colors

__all__ = ["GraspViewer", "MAX_GRASPS_SHOWN", "colour_values"]

#: Most grasps the slider offers (each is one mesh in the page).
MAX_GRASPS_SHOWN = 100


def colour_values(grasps: Grasps) -> tuple[str, np.ndarray]:
    """``(label, (k,) values)`` that colour the grasps: ``meta["p_success"]`` if present, else the score."""
    if "p_success" in grasps.meta:
        return "p_success", np.asarray(grasps.meta["p_success"], dtype=np.float64)
    return "score", np.asarray(grasps.scores, dtype=np.float64)


def _colour_bar_html(label: str, lo: float, hi: float) -> str:
    stops = ", ".join(f"rgb({r},{g},{b})" for r, g, b in score_colors(np.linspace(0, 1, 5), 0, 1))
    return (
        f'<div style="font: 12px sans-serif; padding: 0 8px">{label}'
        f'<div style="height: 12px; border-radius: 3px; background: linear-gradient(to right, {stops})"></div>'
        f'<div style="display: flex; justify-content: space-between"><span>{lo:.3g}</span><span>{hi:.3g}</span></div></div>'
    )


def grasp_details(grasps: Grasps, i: int) -> str:
    """Markdown of grasp ``i``: pose, score, width, its meta entries (reasons) and ``to_ros_pose()``."""
    g = grasps[i]
    lines = [f"**grasp {i}** of {len(grasps)} ({grasps.method} / {grasps.gripper})",
             f"- score: {g.score:.4f}",
             f"- position (m): {np.array2string(g.position, precision=4)}",
             f"- approach z: {np.array2string(g.approach, precision=3)}",
             f"- closing x: {np.array2string(g.closing, precision=3)}"]
    if np.isfinite(g.width):
        lines.append(f"- width (m): {g.width:.4f}")
    for k, v in g.meta.items():
        lines.append(f"- {k}: {v}")
    if grasps.info.get("frame_id"):
        lines.append(f"- frame: {grasps.info['frame_id']}")
    lines.append("\n```json\n" + json.dumps(g.to_ros_pose(), indent=1) + "\n```")
    return "\n".join(lines)


class GraspViewer:
    """One cloud, its grasps and the controls, served to any browser that connects.

    Parameters
    ----------
    cloud : Cloud or (N, 3) array-like
        Points in metres.
    grasps : Grasps, optional
        Shown as given; otherwise planned with ``method`` / ``gripper``.
    method : str
        Planner (see :func:`graspkit.available_planners`).
    gripper : str, optional
        Gripper name; default per planner.
    up : (3,) float
        Direction against gravity in the cloud frame (the camera's up, and the planners' ``up``).
    top : int
        Grasps drawn at first (the slider changes it).
    max_points : int
        Clouds with more finite points are subsampled evenly to this many.
    rng : None, int or Generator
        Seed of the planners.
    environment : str, optional
        A viser HDRI environment map (``"warehouse"``, ``"studio"``...) for image-based lighting;
        None (default) uses plain lights without shadows, which software WebGL (no GPU) draws
        several times faster.
    """

    def __init__(self, cloud: PointsLike, grasps: Grasps | None = None, *, method: str = "cna",
                 gripper: str | None = None, up: Any = (0.0, 0.0, 1.0), top: int = 10,
                 max_points: int = 500_000, rng: Any = 0, environment: str | None = None) -> None:
        if isinstance(top, bool) or int(top) < 1:
            raise InvalidParameterError(f"top must be >= 1 grasp, got {top!r}")
        if isinstance(max_points, bool) or int(max_points) < 1:
            raise InvalidParameterError(f"max_points must be >= 1, got {max_points!r}")
        self.cloud = as_cloud(cloud, name="cloud")
        self.method, self.gripper, self.up, self.rng = method, gripper, tuple(float(x) for x in up), rng
        self.top, self.max_points, self.environment = int(top), int(max_points), environment
        self.grasps = grasps if grasps is not None else self._plan(method, gripper)
        self.server: Any = None
        self._handles: list[Any] = []
        self._lock = threading.Lock()

    def _plan(self, method: str, gripper: str | None) -> Grasps:
        from ..planners import plan_grasps

        return plan_grasps(self.cloud, method=method, gripper=gripper, rng=self.rng, up=self.up).sorted()

    # -- serving ---------------------------------------------------------------------------
    def start(self, port: int = 8080, host: str = "127.0.0.1") -> "GraspViewer":
        """Start serving on ``http://host:port`` (in background threads) and return self."""
        try:
            import viser
        except ImportError:
            raise GraspkitError("the viewer needs viser: pip install 'graspkit[viz]'") from None
        self.server = viser.ViserServer(host=host, port=int(port), verbose=False)
        self.server.scene.set_up_direction(np.asarray(self.up))
        self.server.scene.configure_environment_map(self.environment)
        self.server.scene.configure_default_lights(True, cast_shadow=self.environment is not None)
        self._add_cloud()
        self._add_gui()
        self._draw_grasps()
        return self

    @property
    def url(self) -> str:
        """The page's address."""
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def stop(self) -> None:
        """Stop the server."""
        if self.server is not None:
            self.server.stop()
            self.server = None

    def _add_cloud(self) -> None:
        c = self.cloud.finite()
        keep = np.linspace(0, len(c) - 1, self.max_points).astype(int) if len(c) > self.max_points else slice(None)
        pts, cols = c.points[keep], cloud_colors(c)[keep]
        self.points_shown = len(pts)
        lo, hi = (pts.min(axis=0), pts.max(axis=0)) if len(pts) else (np.zeros(3), np.ones(3))
        extent = float(np.linalg.norm(hi - lo)) or 1.0
        self.server.scene.add_point_cloud("/cloud", pts.astype(np.float32), cols, point_size=extent / 250,
                                          point_shape="circle", precision="float32")
        centre = (lo + hi) / 2
        up = np.asarray(self.up) / np.linalg.norm(self.up)
        side = np.cross(up, [1.0, 0.0, 0.0])
        side = side if np.linalg.norm(side) > 1e-6 else np.cross(up, [0.0, 1.0, 0.0])
        eye = centre + up * 1.5 * extent + side / np.linalg.norm(side) * 1.3 * extent  # cloud and grippers in view
        cam = self.server.initial_camera
        cam.position, cam.look_at, cam.up = tuple(eye), tuple(centre), tuple(up)

    def _add_gui(self) -> None:
        from ..planners import available_planners

        gui = self.server.gui
        n = max(1, min(len(self.grasps), MAX_GRASPS_SHOWN))
        self.slider = gui.add_slider("top-k grasps", min=1, max=max(n, 2), step=1, initial_value=min(self.top, n))
        self.colour_bar = gui.add_html("")
        methods = [m for m in available_planners() if m != "clutter"]
        self.method_dd = gui.add_dropdown("planner", methods, initial_value=self.method if self.method in methods else methods[0])
        grippers = ["default"] + sorted(GRIPPERS)
        self.gripper_dd = gui.add_dropdown("gripper", grippers, initial_value=self.gripper if self.gripper in grippers else "default")
        self.replan = gui.add_button("re-plan")
        self.status = gui.add_markdown("")
        self.details = gui.add_markdown("click a grasp to see its pose")
        self.slider.on_update(lambda _: self._show_top())
        self.replan.on_click(lambda _: self.replan_now())

    def replan_now(self) -> Grasps:
        """Plan again with the planner and gripper chosen in the page, and redraw."""
        gripper = None if self.gripper_dd.value == "default" else self.gripper_dd.value
        self.status.content = f"planning with {self.method_dd.value}..."
        try:
            self.grasps = self._plan(self.method_dd.value, gripper)
        except GraspkitError as exc:  # e.g. a planner that cannot use this gripper
            self.status.content = f"**error:** {exc}"
            return self.grasps
        n = max(1, min(len(self.grasps), MAX_GRASPS_SHOWN))
        self.slider.max = max(n, 2)
        self.slider.value = min(self.slider.value, n)
        self._draw_grasps()
        return self.grasps

    def _draw_grasps(self) -> None:
        with self._lock:
            for h in self._handles:
                h.remove()
            self._handles = []
            g = self.grasps.top(MAX_GRASPS_SHOWN)
            label, values = colour_values(g)
            lo, hi = (float(np.nanmin(values)), float(np.nanmax(values))) if len(g) else (0.0, 1.0)
            self.colour_bar.content = _colour_bar_html(label, lo, hi)
            colours = score_colors(values, lo, hi)
            reason = "" if len(g) else f" (no grasp: {self.grasps.reason})"
            self.status.content = f"{self.grasps.method} / {self.grasps.gripper}: {len(self.grasps)} grasp(s){reason}"
            for i, (pose, width) in enumerate(zip(g.poses, g.widths)):
                v, f = gripper_mesh(g.gripper or "pincher", None if not np.isfinite(width) else width)
                h = self.server.scene.add_mesh_simple(
                    f"/grasps/{i:03d}", v.astype(np.float32), f.astype(np.uint32), color=tuple(int(x) for x in colours[i]),
                    wxyz=quat_wxyz_from_matrix(pose[:3, :3]), position=pose[:3, 3], visible=i < self.slider.value,
                    cast_shadow=self.environment is not None, receive_shadow=False)
                h.on_click(lambda _e, i=i: self._select(i))
                self._handles.append(h)

    def _show_top(self) -> None:
        with self._lock:
            for i, h in enumerate(self._handles):
                h.visible = i < self.slider.value

    def _select(self, i: int) -> None:
        self.details.content = grasp_details(self.grasps, i)
