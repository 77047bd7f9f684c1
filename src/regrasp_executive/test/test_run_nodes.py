"""scripts/run_nodes.sh starts every implemented node and stops them all on SIGTERM."""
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
