"""The README's `ros2` command lines, run literally (read from README.md) with whichever
`ros2` the environment has -- the project's stand-in in the wheel environment -- and
checked by their effect: the nodes come up, the session models the box, the status and
the parameter are what the graph says, the session's bag holds /clock and the latched
topics' QoS, and `ros2 bag play` of it into a fresh perception node rebuilds its model."""
import os
import re
import shlex
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from regrasp_testing import ROOT, NodeProcess, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.integration]

SESSION_TIMEOUT = 900.0  # s of wall time for the box on a loaded 2-core machine


def readme_commands(section: str) -> list[str]:
    """The `ros2 ...` lines of the code blocks of one README section (comments removed)."""
    text = (ROOT / "README.md").read_text()
    body = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    lines = []
    for block in re.findall(r"```bash\n(.*?)```", body, re.S):
        for line in block.splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            if line.startswith("ros2 "):
                lines.append(line)
    return lines


def shell(line: str, cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    """A README line as a user types it, in a shell with `source scripts/env.sh`."""
    cmd = f"source {shlex.quote(str(ROOT / 'scripts' / 'env.sh'))} && {line}"
    return subprocess.run(["bash", "-c", cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout)


def start(line: str, cwd: Path, log: Path) -> subprocess.Popen:
    cmd = f"source {shlex.quote(str(ROOT / 'scripts' / 'env.sh'))} && exec {line}"
    with open(log, "w") as f:
        return subprocess.Popen(["bash", "-c", cmd], cwd=cwd, stdout=f, stderr=subprocess.STDOUT,
                                start_new_session=True)


def echo_yaml(out: str) -> dict:
    """The first message of `ros2 topic echo` output."""
    return yaml.safe_load(out.split("\n---", 1)[0])


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """The README's graph and session lines, run in order; their outputs."""
    cwd = tmp_path_factory.mktemp("readme")
    run_lines = readme_commands("Running the nodes")
    use = readme_commands("Starting a modeling session")
    assert [ln.split()[2:4] for ln in run_lines] == [["regrasp_sim", "sim_node"],
                                                      ["regrasp_perception", "perception_node"],
                                                      ["regrasp_planner", "planner_node"],
                                                      ["regrasp_executive", "executive_node"]], run_lines
    procs = [start(ln, cwd, cwd / f"{ln.split()[2]}.log") for ln in run_lines]
    out = {"cwd": cwd, "use": use}
    try:
        # What a user waits for before the first call: each node saying it is ready.
        ready = {"regrasp_sim": "regrasp_sim ready", "regrasp_perception": "robot model ready",
                 "regrasp_planner": "robot model ready", "regrasp_executive": "executive ready"}
        for pkg, text in ready.items():
            wait_for(lambda: text in (cwd / f"{pkg}.log").read_text(), 300, what=f"{pkg}: '{text}'")
        call = next(ln for ln in use if ln.startswith("ros2 service call /regrasp/start_modeling"))
        assert call.endswith('"{object: box}"'), call
        r = shell(call, cwd, 300)
        out["call"] = r
        assert r.returncode == 0, r.stdout + r.stderr
        sid = re.search(r"session_id='([^']+)'", r.stdout)
        out["session_id"] = sid.group(1) if sid else None
        assert "accepted=True" in r.stdout, r.stdout
        for key, prefix in (("status", "ros2 topic echo /regrasp/status --once"),
                            ("result", "ros2 topic echo /regrasp/result --once"),
                            ("param", "ros2 param get /regrasp_executive default_selector"),
                            ("cancel", "ros2 service call /regrasp/cancel std_srvs/srv/Trigger")):
            line = next(ln for ln in use if ln.startswith(prefix))
            out[key] = shell(line, cwd, SESSION_TIMEOUT if key == "result" else 120)
        out["logs"] = "\n".join(f"--- {p.name}\n{p.read_text()[-3000:]}" for p in sorted(cwd.glob("*.log")))
    finally:
        for p in procs:
            NodeProcess.kill_group(p)
    yield out


def test_readme_lines_start_the_graph_and_model_the_box(session):
    call, logs = session["call"], session["logs"]
    assert "requester: making request: regrasp_interfaces.srv.StartModeling_Request(object='box'" in call.stdout
    assert "accepted=True" in call.stdout, call.stdout + logs
    sid = session["session_id"]
    assert sid

    status = echo_yaml(session["status"].stdout)
    from regrasp_interfaces.msg import ModelingStatus
    names = {k[len("STATE_"):] for k in dir(ModelingStatus) if k.startswith("STATE_")}
    assert status["session_id"] == sid and status["state_name"] in names, session["status"].stdout

    result = echo_yaml(session["result"].stdout)
    assert result["session_id"] == sid and result["object"] == "box"
    assert result["status"] == "DONE", f"{result['status']}: {result['detail']}\n{logs}"
    out_dir = Path(result["output_dir"])
    assert out_dir == session["cwd"] / "results" / sid and (out_dir / "model.ply").exists()

    configured = yaml.safe_load((ROOT / "src/regrasp_executive/config/executive.yaml").read_text())
    want = configured["regrasp_executive"]["ros__parameters"]["default_selector"]
    assert session["param"].stdout.strip() == f"String value is: {want}", session["param"].stdout
    assert "success=False" in session["cancel"].stdout and "no session is running" in session["cancel"].stdout


def test_bag_info_shows_clock_and_the_latched_qos(session):
    sid = session["session_id"]
    line = next(ln for ln in session["use"] if ln.startswith("ros2 bag info"))
    r = shell(line.replace("<session_id>", sid), session["cwd"], 120)
    assert r.returncode == 0, r.stderr
    topics = {m.group(1): m.group(0) for m in re.finditer(r"Topic: (\S+) \| .*", r.stdout)}
    assert "/clock" in topics and int(re.search(r"Count: (\d+)", topics["/clock"]).group(1)) > 0, r.stdout
    for t in ("/robot_description", "/regrasp/perception/events", "/regrasp/perception/view_cloud"):
        assert t in topics, r.stdout
    meta = yaml.safe_load((session["cwd"] / "results" / sid / "bag" / "metadata.yaml").read_text())
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]}
    for latched in ("/robot_description", "/regrasp/perception/model"):
        q = offered[latched]
        q = yaml.safe_load(q) if isinstance(q, str) else q
        assert q and all(p["durability"] in ("transient_local", 1) for p in q), (latched, q)
    if "regrasp_ros2cli" in shell("command -v ros2", session["cwd"], 30).stdout:
        assert topics["/robot_description"].endswith("QoS: reliable transient_local"), topics["/robot_description"]


def test_bag_play_into_a_fresh_perception_node_rebuilds_the_model(session, tmp_path):
    from regrasp_common.core.metrics import chamfer_l1
    from regrasp_perception.tools.rebuild_model import read_session
    import open3d as o3d

    sid, cwd = session["session_id"], session["cwd"]
    bag = cwd / "results" / sid / "bag"
    use = session["use"]
    follow = next(ln for ln in use if ln.startswith("ros2 run regrasp_perception perception_node"))
    play = next(ln for ln in use if ln.startswith("ros2 bag play") and "--topics" in ln)
    assert "follow_recording:=true" in follow
    node = start(follow, tmp_path, tmp_path / "perception.log")
    try:
        log = tmp_path / "perception.log"
        # Up and subscribed; its robot description comes from the bag.
        wait_for(lambda: "following a recorded session" in log.read_text(), 120, what="the fresh perception node")
        r = shell(play.replace("results/<session_id>/bag", str(bag)), tmp_path, SESSION_TIMEOUT)
        assert r.returncode == 0, r.stdout + r.stderr
        # Every recorded view applied (the follower's log line counts them), then saved.
        _, events, _, _ = read_session(bag)
        n_views = sum(e["event"] == "add_view" for e in events)
        wait_for(lambda: re.search(rf", {n_views} view\(s\)", log.read_text()) is not None, 300,
                 what=f"{n_views} followed views")
        out = tmp_path / "replayed.ply"
        s = shell(f'ros2 service call /regrasp/perception/save_model regrasp_interfaces/srv/SaveModel '
                  f'"{{path: {out}}}"', tmp_path, 120)
        assert "success=True" in s.stdout, s.stdout + log.read_text()[-3000:]
    finally:
        NodeProcess.kill_group(node)
    online = np.asarray(o3d.io.read_point_cloud(str(cwd / "results" / sid / "model.ply")).points)
    replayed = np.asarray(o3d.io.read_point_cloud(str(out)).points)
    assert len(online) > 1000
    assert chamfer_l1(online, replayed) * 1000 < 0.5
