"""scripts/run_nodes.sh starts every node with `ros2 run` and stops them all on SIGTERM,
also when a second signal arrives during the stop."""
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from regrasp_testing import ROOT, wait_for

pytestmark = pytest.mark.integration


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is gone for our purpose.
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def _group_members(pgid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                out.append(int(d.name))
    return out


def test_run_nodes_starts_and_stops_every_node(tmp_path, ros_node):
    import rclpy

    # The live viewer starts only with --viewer.
    expected = sorted(p.stem for p in (ROOT / "src").glob("regrasp_*/regrasp_*/*_node.py") if p.stem != "viewer_node")
    assert expected == ["executive_node", "perception_node", "planner_node", "sim_node",
                        "state_publisher_node"], expected
    log_dir = tmp_path / "nodes"
    script = subprocess.Popen([str(ROOT / "scripts" / "run_nodes.sh"), "--log-dir", str(log_dir)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              start_new_session=True)
    pids = []
    try:
        def started():
            text = (log_dir / "pids").read_text() if (log_dir / "pids").exists() else ""
            pids[:] = [int(line.split()[0]) for line in text.splitlines() if line.strip()]
            return len(pids) == len(expected)
        wait_for(started, 60, what=f"{len(expected)} nodes to start")
        names = {"sim_node": "regrasp_sim", "perception_node": "regrasp_perception",
                 "planner_node": "regrasp_planner", "executive_node": "regrasp_executive",
                 "state_publisher_node": "regrasp_state_publisher"}
        want = {names[e] for e in expected}

        def all_in_graph():
            rclpy.spin_once(ros_node, timeout_sec=0.2)
            return want <= set(ros_node.get_node_names())
        wait_for(all_in_graph, 90, what=f"nodes {sorted(want)} in the ROS graph")
        assert all(_alive(p) for p in pids)
        for e in expected:
            assert (log_dir / f"{e}.log").exists(), f"no log for {e}"

        os.kill(script.pid, signal.SIGTERM)
        out, _ = script.communicate(timeout=60)
        assert "all nodes stopped" in out, out
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(p) or _group_members(p) for p in pids):
            time.sleep(0.1)
        left = [p for p in pids if _alive(p) or _group_members(p)]
        assert not left, f"processes left after SIGTERM: {left}\n{out}"
    finally:
        if script.poll() is None:
            os.killpg(script.pid, signal.SIGKILL)
        for p in pids:
            for q in _group_members(p):
                os.kill(q, signal.SIGKILL)


BUSY_NODE = """#!/usr/bin/env python3
# A node stuck in work that no INT or TERM interrupts (only SIGKILL ends it), with a child.
import signal, subprocess, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
child = subprocess.Popen(["sleep", "600"])
open(sys.argv[1], "w").write(str(child.pid))
while True:
    time.sleep(0.05)
"""


def _busy_package(prefix: Path, ready: Path) -> None:
    """An installed package `busy_pkg` (ament index + lib/busy_pkg/busy_node) under prefix."""
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "busy_pkg").write_text("")
    exe = prefix / "lib" / "busy_pkg" / "busy_node"
    exe.parent.mkdir(parents=True)
    exe.write_text(BUSY_NODE.replace("sys.argv[1]", repr(str(ready))))
    exe.chmod(0o755)


def test_second_term_during_the_stop_leaves_no_process(tmp_path):
    """Two TERMs 0.3 s apart while a node ignores them: the second one hastens the stop
    (TERM, then KILL sooner), and the runner leaves only once every process is gone."""
    ready = tmp_path / "ready"
    _busy_package(tmp_path / "prefix", ready)
    env = {**os.environ, "AMENT_PREFIX_PATH": f"{tmp_path / 'prefix'}:{os.environ.get('AMENT_PREFIX_PATH', '')}"}
    log_dir = tmp_path / "nodes"
    script = subprocess.Popen([str(ROOT / "scripts" / "run_nodes.sh"), "--log-dir", str(log_dir),
                               "--only", "busy_pkg/busy_node"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, start_new_session=True)
    node_pid = child_pid = None
    try:
        wait_for(lambda: ready.exists() and ready.read_text().strip(), 60, what="the busy node to start")
        child_pid = int(ready.read_text())
        node_pid = int((log_dir / "pids").read_text().split()[0])
        os.kill(script.pid, signal.SIGTERM)
        time.sleep(0.3)  # the test's subject: a second signal 0.3 s into the stop
        os.kill(script.pid, signal.SIGTERM)
        out, _ = script.communicate(timeout=60)
        left = [p for p in (node_pid, child_pid) if _alive(p)] + _group_members(node_pid)
        assert not left, f"processes left after two TERMs: {left}\n{out}"
        assert script.returncode == 0, out
        assert "hastening" in out and "all nodes stopped" in out, out
    finally:
        if script.poll() is None:
            os.killpg(script.pid, signal.SIGKILL)
        for p in ([node_pid] if node_pid else []):
            for q in _group_members(p):
                os.kill(q, signal.SIGKILL)
