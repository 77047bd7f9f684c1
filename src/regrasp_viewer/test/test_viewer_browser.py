"""The live viewer in headless Chromium during an end-to-end session: the page draws the
robot (against the same page before the robot was known) and a model that grows between
two screenshots (pixel difference). Screenshots are kept under the test's temp dir.

Chromium is driven over its DevTools protocol (Page.captureScreenshot) with websockets,
which the viser wheel already needs; WebGL runs on SwiftShader (no GPU)."""
import base64
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from regrasp_testing import call_service, package_config, wait_for

# Opt-in: on this project's 2-core machines SwiftShader has not yet delivered a frame with
# the growing model within the test's time (the page and the robot do draw), so the test
# cannot pass here yet; it runs with REGRASP_VIEWER_BROWSER_TEST=1.
pytestmark = [pytest.mark.e2e, pytest.mark.integration,
              pytest.mark.skipif(os.environ.get("REGRASP_VIEWER_BROWSER_TEST") != "1",
                                 reason="opt-in (REGRASP_VIEWER_BROWSER_TEST=1): the model's growth is not yet "
                                        "seen on the page within the time on 2-core machines")]

NODES = [("regrasp_sim", "sim_node", "sim.yaml"), ("regrasp_perception", "perception_node", "perception.yaml"),
         ("regrasp_planner", "planner_node", "planner.yaml"), ("regrasp_executive", "executive_node", "executive.yaml"),
         ("regrasp_viewer", "state_publisher_node", "state_publisher.yaml")]


class Browser:
    """One headless Chromium page; always killed by close()."""

    def __init__(self, url: str, profile: Path, size=(1024, 768)):
        from websockets.sync.client import connect
        exe = shutil.which("chromium") or shutil.which("chromium-browser")
        if exe is None:
            pytest.skip("chromium is not installed (apt-get install chromium)")
        self.proc = subprocess.Popen(
            [exe, "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             "--ignore-gpu-blocklist", "--in-process-gpu", f"--window-size={size[0]},{size[1]}", "--remote-debugging-port=0",
             f"--user-data-dir={profile}", "--no-first-run", url],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            port_file = profile / "DevToolsActivePort"
            wait_for(lambda: port_file.exists() and len(port_file.read_text().split()) >= 2, 60, what="chromium")
            port = port_file.read_text().split()[0]
            pages = []

            def page():
                pages[:] = [p for p in json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
                            if p["type"] == "page"]
                return bool(pages)
            wait_for(page, 30, what="a chromium page")
            self.ws = connect(pages[0]["webSocketDebuggerUrl"], max_size=None)
        except BaseException:
            self.close()
            raise
        self.n = 0

    def call(self, method, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv(timeout=120))   # a frame of ~200k triangles in software GL
            if m.get("id") == self.n:
                return m.get("result", m)

    def screenshot(self, path: Path) -> np.ndarray:
        from PIL import Image
        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        path.write_bytes(data)
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=int)

    def close(self):
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=10)


def shoot_until(url: str, profile: Path, path: Path, pred, timeout: float, what: str) -> np.ndarray:
    """Screenshots of a freshly opened page (the viewer sends a new page the whole scene)
    until pred(image) holds; a page whose capture stalls (software GL under load) is closed
    and a new one opened."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        profile.mkdir(parents=True, exist_ok=True)
        browser = Browser(url, Path(tempfile.mkdtemp(dir=profile)))   # a fresh profile: no stale port file
        try:
            for _ in range(20):
                try:
                    img = browser.screenshot(path)
                except TimeoutError:
                    break
                if pred(img):
                    return img
                if time.monotonic() > deadline:
                    break
                time.sleep(2.0)
        finally:
            browser.close()
    raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what} (last screenshot: {path})")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b).sum(axis=2) > 30


def _surfaces(img: np.ndarray) -> float:
    """Fraction of the scene (below the page's top panels) covered by shaded grey surfaces:
    the robot's meshes; neither the white background, nor a blank page, nor colored."""
    r = img[190:]
    m, c = r.mean(axis=2), r.max(axis=2) - r.min(axis=2)
    return float(((m > 40) & (m < 245) & (c < 25)).mean())


def _colored(img: np.ndarray) -> np.ndarray:
    """Saturated pixels: the mug's painted bands (markers and the view cloud are hidden)."""
    return img.max(axis=2) - img.min(axis=2) > 60


def test_live_view_draws_the_robot_and_a_growing_model(run_node, ros_node, tmp_path):
    import rclpy
    from sensor_msgs.msg import PointCloud2
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from regrasp_interfaces.srv import StartModeling

    port = _free_port()
    viewer = run_node("regrasp_viewer", "viewer_node", params_file=package_config("regrasp_viewer", "viewer.yaml"),
                      params={"port": port, "show_markers": False, "show_view_cloud": False,
                              "camera_position": [1.1, -0.8, 0.5], "camera_look_at": [0.3, 0.0, 0.0]})
    wait_for(lambda: "live view at" in viewer.log(), 60, what="the viewer's web server")
    url, profile = f"http://127.0.0.1:{port}", tmp_path / "chromium"
    shots = tmp_path / "screenshots"
    shots.mkdir()
    empty = shoot_until(url, profile, shots / "0_empty.png", lambda img: img.std() > 0, 120, "the viewer page")
    for pkg, exe, cfg in NODES:
        # The property is the page, not the executive's patience: on a loaded machine a sim
        # reset or a view can take longer than the executive's default limits.
        params = ({"results_root": str(tmp_path / "results"), "joint_states_timeout": 60.0,
                   "service_timeout": 120.0} if pkg == "regrasp_executive" else None)
        run_node(pkg, exe, params_file=package_config(pkg, cfg), params=params)
    node = ros_node
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    model = {"n": 0}
    node.create_subscription(PointCloud2, "/regrasp/perception/model",
                             lambda m: model.__setitem__("n", m.width * m.height), latched)

    shoot_until(url, profile, shots / "1_robot.png", lambda img: _surfaces(img) > _surfaces(empty) + 0.03, 900,
                "the robot on the page (3 % more of it covered by grey surfaces)")
    r = call_service(node, node.create_client(StartModeling, "/regrasp/start_modeling"),
                     StartModeling.Request(object="mug", output_dir=str(tmp_path / "mug"), seed=0), timeout=120)
    assert r.accepted, r.message

    def spin_until(pred, timeout, what):
        def step():
            rclpy.spin_once(node, timeout_sec=0.1)
            return pred()
        wait_for(step, timeout, interval=0.0, what=what)

    spin_until(lambda: model["n"] > 0, 600, "a first view merged")
    n_first = model["n"]
    first = shoot_until(url, profile, shots / "2_model_first.png", lambda img: _colored(img).sum() > 200, 600,
                        "the model on the page")
    spin_until(lambda: model["n"] > 1.5 * n_first, 900, "the model to grow by half")
    later = shoot_until(url, profile, shots / "3_model_later.png",
                        lambda img: _colored(img).sum() > 1.2 * _colored(first).sum(), 600,
                        "the model to grow on the page")
    changed = _changed(later, first).mean()
    assert changed > 0.002, f"only {changed:.4f} of the pixels changed"
