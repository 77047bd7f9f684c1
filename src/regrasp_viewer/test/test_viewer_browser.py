"""The live viewer in headless Chromium during an end-to-end session: the page draws the
robot (against the same page before the robot was known) and a model that grows between
two screenshots (pixel difference). Screenshots are kept under the test's temp dir.

Chromium is driven over its DevTools protocol (Page.captureScreenshot) with websockets,
which the viser wheel already needs; WebGL runs on SwiftShader (no GPU). One page stays
open for the whole test, as a user's tab would: it receives the scene once and then only
the changes. A capture returns once the page has drawn a frame; the viewer keeps that
frame cheap enough for software GL on a loaded 2-core machine (robot_max_triangles,
no shadows), so every wait below is on a condition of the page or of the session, each
with its own timeout."""
import base64
import io
import json
import os
import re
import shutil
import signal
import subprocess
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from regrasp_testing import call_service, package_config, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.integration]

NODES = [("regrasp_sim", "sim_node", "sim.yaml"), ("regrasp_perception", "perception_node", "perception.yaml"),
         ("regrasp_planner", "planner_node", "planner.yaml"), ("regrasp_executive", "executive_node", "executive.yaml"),
         ("regrasp_viewer", "state_publisher_node", "state_publisher.yaml")]
# One frame of the scene in software GL while the session runs beside it: measured at
# 8-30 s on 2 cores under a load of 15 (the full 205k-triangle robot with shadows: 75-95 s).
CAPTURE_TIMEOUT = 240.0


class Browser:
    """One headless Chromium page; always killed by close()."""

    def __init__(self, url: str, profile: Path, size=(1024, 768)):
        from websockets.sync.client import connect
        exe = shutil.which("chromium") or shutil.which("chromium-browser")
        if exe is None:
            pytest.skip("chromium is not installed (apt-get install chromium)")
        profile.mkdir(parents=True, exist_ok=True)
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

    def call(self, method, timeout=60.0, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        deadline = time.monotonic() + timeout      # other messages must not extend the wait
        while True:
            m = json.loads(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.0)))
            if m.get("id") == self.n:
                return m.get("result", m)

    def text(self) -> str:
        r = self.call("Runtime.evaluate", expression="document.body ? document.body.innerText : ''",
                      returnByValue=True)
        return r.get("result", {}).get("value", "")

    def screenshot(self, path: Path) -> np.ndarray:
        from PIL import Image
        data = base64.b64decode(self.call("Page.captureScreenshot", timeout=CAPTURE_TIMEOUT, format="png")["data"])
        path.write_bytes(data)
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=int)

    def shoot_until(self, path: Path, measure, pred, timeout: float, what: str, spin=None) -> np.ndarray:
        """Screenshots until pred(measure(image)) holds (the last one is kept at `path`);
        a timeout names the last measures."""
        seen, shot = [], {}

        def ok():
            if spin is not None:
                spin()
            shot["img"] = self.screenshot(path)
            seen.append(measure(shot["img"]))
            return pred(seen[-1])
        try:
            wait_for(ok, timeout, interval=0.5, what=what)
        except TimeoutError as exc:
            raise TimeoutError(f"{exc}; last measures {seen[-5:]} (last screenshot: {path})") from None
        return shot["img"]

    def set_checkbox(self, label: str, on: bool) -> None:
        """Click the page's checkbox of that label if it is not already `on`."""
        js = f"""(() => {{
            const l = [...document.querySelectorAll('label')].find(e => e.textContent.trim() === {json.dumps(label)});
            const box = l && document.getElementById(l.htmlFor);
            if (!box) return 'missing';
            if (box.checked !== {json.dumps(on)}) box.click();
            return 'ok'; }})()"""
        r = self.call("Runtime.evaluate", expression=js, returnByValue=True)
        assert r.get("result", {}).get("value") == "ok", f"no checkbox '{label}' on the page: {r}"

    def close(self):
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=10)


@pytest.fixture
def browser():
    opened = []
    yield lambda url, profile: opened.append(Browser(url, profile)) or opened[-1]
    for b in opened:
        b.close()


def _surfaces(img: np.ndarray) -> float:
    """Fraction of the scene (below the page's top panels) covered by solid grey surfaces:
    the robot's meshes; neither the white background, nor a blank page, nor colored, nor the
    grid's thin lines (a pixel counts when its whole 5x5 neighbourhood is grey)."""
    r = img[190:]
    m, c = r.mean(axis=2), r.max(axis=2) - r.min(axis=2)
    grey = (m > 40) & (m < 245) & (c < 25)
    solid = grey[2:-2, 2:-2].copy()
    h, w = solid.shape
    for dy in range(5):
        for dx in range(5):
            solid &= grey[dy:dy + h, dx:dx + w]
    return float(solid.mean())


def _area(img: np.ndarray, bare: np.ndarray) -> int:
    """Pixels of the scene (below the page's top panels) that differ from the bare page."""
    return int((np.abs(img[190:] - bare[190:]).sum(axis=2) > 30).sum())


def test_live_view_draws_the_robot_and_a_growing_model(run_node, ros_node, browser, tmp_path):
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    from regrasp_interfaces.srv import StartModeling

    # port 0: any free port; the node logs the one it bound.
    viewer = run_node("regrasp_viewer", "viewer_node", params_file=package_config("regrasp_viewer", "viewer.yaml"),
                      params={"port": 0, "show_markers": False, "show_view_cloud": False, "show_object_axes": False,
                              "camera_position": [1.2, -0.8, 0.75], "camera_look_at": [0.4, 0.0, 0.2]})
    wait_for(lambda: "live view at" in viewer.log(), 60, what="the viewer's web server")
    url = re.search(r"live view at (http://\S+)", viewer.log()).group(1)
    # The viewer yields the CPU to the session's nodes (its `niceness`, every thread).
    tids = [int(t) for t in os.listdir(f"/proc/{viewer.pid}/task")]
    assert min(os.getpriority(os.PRIO_PROCESS, t) for t in tids) >= 10
    shots = tmp_path / "screenshots"
    shots.mkdir()
    # fixedDpr: the page draws at one resolution throughout (viser otherwise lowers it while
    # frames are slow, which would change every pixel between two screenshots).
    page = browser(f"{url}/?fixedDpr=1", tmp_path / "chromium")
    # Connected: the page shows the viewer's own layer checkboxes (sent by the server).
    wait_for(lambda: "views and grasps" in page.text(), 120, interval=0.5, what="the page to connect to the viewer")
    empty = page.screenshot(shots / "0_before_robot.png")
    for pkg, exe, cfg in NODES:
        # The property is the page, not the executive's patience: on a loaded machine a sim
        # reset or a view can take longer than the executive's default limits.
        params = ({"results_root": str(tmp_path / "results"), "joint_states_timeout": 60.0, "ping_timeout": 30.0,
                   "peer_wait": 120.0, "service_timeout": 120.0, "planning_timeout": 600.0}
                  if pkg == "regrasp_executive" else None)
        run_node(pkg, exe, params_file=package_config(pkg, cfg), params=params)
    node = ros_node
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    model = {"n": 0}
    node.create_subscription(PointCloud2, "/regrasp/perception/model",
                             lambda m: model.__setitem__("n", m.width * m.height), latched)

    def spin():
        rclpy.spin_once(node, timeout_sec=0.05)

    robot = page.shoot_until(shots / "1_robot.png", _surfaces, lambda f: f > _surfaces(empty) + 0.03, 300,
                             "the robot on the page (3 % more of it covered by grey surfaces)")
    # The model is measured with the robot hidden (its checkbox): the holding hand covers
    # another part of the object in every view, the robot's own motion would count as change,
    # and a frame without the robot's meshes is quick in software GL.
    page.set_checkbox("robot", False)
    bare = page.shoot_until(shots / "1_robot_hidden.png", _surfaces, lambda f: f < _surfaces(empty) + 0.01, 120,
                            "the robot hidden by its checkbox")
    r = call_service(node, node.create_client(StartModeling, "/regrasp/start_modeling"),
                     StartModeling.Request(object="mug", output_dir=str(tmp_path / "mug"), seed=0), timeout=120)
    assert r.accepted, r.message

    wait_for(lambda: (spin(), model["n"] > 0)[1], 600, interval=0.0, what="a first view merged")
    area = lambda img: _area(img, bare)  # noqa: E731
    first = page.shoot_until(shots / "2_model_first.png", area, lambda a: a > 300, 300,
                             "the model on the page (300 pixels)", spin=spin)
    n_first = model["n"]
    wait_for(lambda: (spin(), model["n"] > 2 * n_first)[1], 600, interval=0.0, what="the model to double")
    # How many pixels the model covers depends on how the hand turns the object (a mug seen
    # end-on covers fewer than half of it seen from the side), so the page's growth is not
    # judged by its area: the model (doubled on the topic) is on the page again and the page
    # changed where it is drawn.
    later = page.shoot_until(shots / "3_model_later.png", area, lambda a: a > 300, 300,
                             "the grown model on the page (300 pixels)", spin=spin)
    changed = (np.abs(later - first).sum(axis=2) > 30).mean()
    assert changed > 0.002, f"only {changed:.4f} of the pixels changed"
