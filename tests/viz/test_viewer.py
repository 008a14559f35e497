"""The viewer in a real browser: headless Chromium loads the page and draws the cloud."""

from __future__ import annotations

import base64
import json
import shutil
import socket
import subprocess
import time
import urllib.request
from io import BytesIO

import numpy as np
import pytest

import graspkit
from graspkit.viz.viewer import GraspViewer, grasp_details

#: The test cloud's colour: a magenta that neither the grasp colours (viridis) nor the page use.
MAGENTA = (235, 30, 200)
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--enable-unsafe-swiftshader", "--window-size=1280,800"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cloud(real_data):
    c = graspkit.read_cloud(real_data / "clouds/haf/pcd2.pcd")
    return c.with_fields(rgb=np.tile(np.array(MAGENTA, np.uint8), (len(c), 1)))


def _magenta_pixels(png: bytes) -> int:
    from PIL import Image

    img = np.asarray(Image.open(BytesIO(png)).convert("RGB")).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > 120) & (g < 0.45 * r) & (b > 0.5 * r) & (b < 1.2 * r)).sum())


class _Chromium:
    """Headless Chromium driven over the DevTools protocol (navigate, screenshot)."""

    def __init__(self, user_dir: str) -> None:
        exe = shutil.which("chromium") or shutil.which("chromium-browser")
        if exe is None:
            pytest.fail("headless Chromium is needed for the viewer test and is not installed: "
                        "apt-get install -y chromium")
        self.port = _free_port()
        self.proc = subprocess.Popen([exe, *CHROMIUM_FLAGS, f"--user-data-dir={user_dir}",
                                      f"--remote-debugging-port={self.port}", "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json/list", timeout=5) as r:
                    tabs = json.load(r)
                break
            except OSError:
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    self.close()
                    pytest.fail("Chromium did not open its DevTools port within 60 s")
                time.sleep(0.2)
        from websockets.sync.client import connect

        page = next(t for t in tabs if t["type"] == "page")
        self.ws = connect(page["webSocketDebuggerUrl"], max_size=64 * 2**20, open_timeout=30)
        self._id = 0

    def call(self, method: str, **params):
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            reply = json.loads(self.ws.recv(timeout=60))
            if reply.get("id") == self._id:
                return reply.get("result", {})

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])

    def close(self) -> None:
        if getattr(self, "ws", None) is not None:
            self.ws.close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def test_the_page_draws_the_cloud_in_chromium(cloud, tmp_path):
    viewer = GraspViewer(cloud, method="cna", gripper="vacuum").start(port=_free_port())
    browser = _Chromium(str(tmp_path / "profile"))
    try:
        browser.call("Page.navigate", url=viewer.url)
        deadline, png, drawn = time.monotonic() + 150, b"", 0
        while time.monotonic() < deadline:  # the scene streams in over a websocket: poll
            time.sleep(1.0)
            png = browser.screenshot()
            drawn = _magenta_pixels(png)
            if drawn > 2000:
                break
        (tmp_path / "viewer.png").write_bytes(png)
    finally:
        browser.close()
        viewer.stop()
    assert drawn > 2000, f"only {drawn} cloud-coloured pixels drawn; screenshot in {tmp_path / 'viewer.png'}"
    assert _magenta_pixels(png) < 1280 * 800 // 2  # the cloud, not a magenta page


def test_the_controls_replan_and_filter(cloud):
    viewer = GraspViewer(cloud, method="cna", gripper="vacuum", top=2).start(port=_free_port())
    try:
        n = len(viewer.grasps)
        assert n > 2 and len(viewer._handles) == n
        assert [h.visible for h in viewer._handles] == [True, True] + [False] * (n - 2)
        viewer.slider.value = 3
        viewer._show_top()
        assert sum(h.visible for h in viewer._handles) == 3
        viewer.method_dd.value, viewer.gripper_dd.value = "haf", "wide"
        replanned = viewer.replan_now()
        assert replanned.method == "haf" and replanned.gripper == "wide" and len(viewer._handles) == min(len(replanned), 100)
        # the planners now give p_success, which the viewer colours by
        assert "p_success" in viewer.colour_bar.content and "linear-gradient" in viewer.colour_bar.content
        viewer._select(0)
        assert '"orientation"' in viewer.details.content and "grasp 0" in viewer.details.content
    finally:
        viewer.stop()


def test_details_show_pose_score_reasons_and_ros_pose():
    g = graspkit.Grasps.from_poses(np.eye(4)[None], scores=[0.5]).with_meta(reject_reason=np.array(["tilt"]))
    text = grasp_details(g, 0)
    assert "score: 0.5000" in text and "reject_reason: tilt" in text and '"w": 1.0' in text


def test_a_missing_chromium_fails_with_the_install_line(monkeypatch, tmp_path):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(pytest.fail.Exception, match=r"apt-get install -y chromium"):
        _Chromium(str(tmp_path))


def test_colour_bar_uses_p_success_when_present():
    from graspkit.viz.viewer import colour_values

    g = graspkit.Grasps.from_poses(np.tile(np.eye(4), (2, 1, 1)), scores=[2.0, 1.0])
    assert colour_values(g)[0] == "score"
    label, values = colour_values(g.with_meta(p_success=np.array([0.9, 0.4])))
    assert label == "p_success" and values.tolist() == [0.9, 0.4]
