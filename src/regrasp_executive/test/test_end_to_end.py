"""The whole graph — sim, perception, planner, executive as separate processes over
DDS — models a built-in object through at least one handover, and survives faults."""
import json
import os
import signal
import time

import pytest

from regrasp_testing import call_service, package_config, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.integration]

NODES = [("regrasp_sim", "sim_node", "sim.yaml"), ("regrasp_perception", "perception_node", "perception.yaml"),
         ("regrasp_planner", "planner_node", "planner.yaml"),
         ("regrasp_executive", "executive_node", "executive.yaml")]
E2E_OBJECT = os.environ.get("REGRASP_E2E_OBJECT", "mug")
# Grasp-failure injection takes away candidates: an object with many handover candidates
# (the mug's handle leaves few) keeps that test about detection and retry.
FAILURE_OBJECT = os.environ.get("REGRASP_E2E_FAILURE_OBJECT", "box")


def start_graph(run_node, results_root, sim_params=None):
    procs = {}
    for pkg, exe, cfg in NODES:
        params = {"results_root": str(results_root)} if pkg == "regrasp_executive" else sim_params \
            if pkg == "regrasp_sim" else None
        cfg_path = package_config(pkg, cfg)
        procs[pkg] = run_node(pkg, exe, params_file=cfg_path if cfg_path.exists() else None, params=params)
    return procs


class Client:
    def __init__(self, node):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_srvs.srv import Trigger

        from regrasp_interfaces.msg import ModelingResult, ModelingStatus
        from regrasp_interfaces.srv import StartModeling
        self.node = node
        self.start_cli = node.create_client(StartModeling, "/regrasp/start_modeling")
        self.cancel_cli = node.create_client(Trigger, "/regrasp/cancel")
        self.statuses, self.results = [], []
        latched = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(ModelingStatus, "/regrasp/status", self.statuses.append, 50)
        node.create_subscription(ModelingResult, "/regrasp/result", self.results.append, latched)

    def start(self, obj, out, **kw):
        from regrasp_interfaces.srv import StartModeling
        return call_service(self.node, self.start_cli,
                            StartModeling.Request(object=obj, output_dir=str(out), **kw), timeout=60)

    def cancel(self):
        from std_srvs.srv import Trigger
        return call_service(self.node, self.cancel_cli, Trigger.Request(), timeout=30)

    def spin(self, seconds=0.1):
        import rclpy
        rclpy.spin_once(self.node, timeout_sec=seconds)

    def wait_state(self, session_id, states, timeout):
        found = []

        def seen():
            self.spin()
            found[:] = [s for s in self.statuses if s.session_id == session_id and s.state_name in states]
            return bool(found)
        wait_for(seen, timeout, what=f"session {session_id} in {states}")
        return found[0]

    def wait_for_views(self, session_id, n, timeout):
        wait_for(lambda: (self.spin(), any(s.session_id == session_id and s.views_captured >= n
                                           for s in self.statuses))[1], timeout, what=f"{n} captured view(s)")

    def wait_result(self, session_id, timeout):
        found = []

        def seen():
            self.spin()
            found[:] = [r for r in self.results if r.session_id == session_id]
            return bool(found)
        wait_for(seen, timeout, what=f"result of session {session_id}")
        return found[0]


def connect(procs, ros_node):
    client = Client(ros_node)
    assert client.start_cli.wait_for_service(timeout_sec=90), "executive not up"
    want = {pkg for pkg, _, _ in NODES}
    wait_for(lambda: (client.spin(0.2), want <= set(ros_node.get_node_names()))[1], 120,
             what=f"nodes {sorted(want)}")
    return procs, client


@pytest.fixture
def graph(run_node, ros_node, tmp_path):
    return connect(start_graph(run_node, tmp_path / "results"), ros_node)


def test_models_an_object_through_a_handover_and_rejects_bad_requests(graph, tmp_path):
    procs, c = graph
    # A missing mesh path is refused before anything moves; the executive stays usable.
    bad = c.start(str(tmp_path / "no_such_mesh.stl"), tmp_path / "bad")
    assert not bad.accepted and "does not exist" in bad.message

    out = tmp_path / "session"
    first = c.start(E2E_OBJECT, out, seed=0)
    assert first.accepted, first.message
    busy = c.start(E2E_OBJECT, tmp_path / "second")
    assert not busy.accepted and "busy" in busy.message

    result = c.wait_result(first.session_id, timeout=900)
    summary = json.loads((out / "summary.json").read_text())
    logs = "\n".join(p.log()[-3000:] for p in procs.values())
    assert result.status == "DONE", f"{result.status}: {result.detail}\n{logs}"
    assert summary["status"] == "DONE"
    assert summary["end_reason"] == summary["transitions"][-1]["detail"]      # why it ended, said once
    assert summary["finish_rule"] == "prediction" and 0.0 <= summary["predicted_unseen_fraction"] <= 1.0
    assert summary["regrasps"] >= 1
    assert summary["views_captured"] >= 6
    # Checked against ground truth (evaluation only): most of the true surface is
    # within 5 mm of the model and the model lies on it.
    assert summary["coverage"] >= 0.85, summary
    assert summary["f_score_5mm"] >= 0.85, summary
    assert 0 < summary["chamfer_l1_mm"] < 5.0, summary
    for f in ("model.ply", "mesh.ply"):
        assert (out / f).stat().st_size > 1000, f
    assert (out / "bag" / "metadata.yaml").exists(), "no bag recorded"
    # The recorded session replays into the same model offline (same code path as online).
    import subprocess

    import numpy as np
    import open3d as o3d
    from scipy.spatial import cKDTree

    from regrasp_testing import executable
    rebuilt = out / "rebuilt.ply"
    subprocess.run([str(executable("regrasp_perception", "rebuild_model")), "--bag", str(out / "bag"),
                    "--out", str(rebuilt)], check=True, timeout=300)
    a = np.asarray(o3d.io.read_point_cloud(str(out / "model.ply")).points)
    b = np.asarray(o3d.io.read_point_cloud(str(rebuilt)).points)
    chamfer = 0.5 * (cKDTree(b).query(a)[0].mean() + cKDTree(a).query(b)[0].mean())
    assert chamfer < 0.0005, f"offline rebuild differs: Chamfer {chamfer * 1000:.2f} mm"
    # The bag holds the sim's ground truth too: the replay benchmark scores the same model
    # and checks where every view was placed against where the object really was.
    assert len(summary["true_hand_in_mesh"]) == 4
    replay = out / "replay.json"
    subprocess.run([str(executable("regrasp_executive", "replay_benchmark")), str(out), "--out", str(replay)],
                   check=True, timeout=300)
    row = json.loads(replay.read_text())["sessions"][0]
    assert abs(row["replay"]["f_score_5mm"] - summary["f_score_5mm"]) < 0.002, row["replay"]
    assert row["ground_truth"] and row["tracking"]["views_checked"] >= 6, row.get("tracking")
    # The object frame tracked through the handover: views land a few mm from the truth.
    assert row["tracking"]["median_mm"] < 5.0, row["tracking"]
    assert row["tracking"]["surface_median_mm"] < 5.0, row["tracking"]
    # The executive wrote the session report; opened in headless Chromium (screenshot kept
    # under tmp_path) it shows the model from six directions, the heat map, the mesh, the
    # sim's picture of the start and of every handover, and the plots.
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    import report_browser
    pictures = [f"{kind}_{d}" for kind in ("model", "heat", "mesh") for d in ("+x", "-x", "+y", "-y", "+z", "-z")]
    pictures += ["heat_scale", "plot_views", "plot_coverage", "plot_timeline"]
    pictures += [f"grasp_{k}" for k in range(len(summary["grasp_sequence"]))]
    shot = report_browser.screenshot(out / "report.html", tmp_path / "report.png")
    report_browser.check_pictures(out / "report.html", shot, pictures)
    # Status was published on every transition, in order.
    names = [s.state_name for s in c.statuses if s.session_id == first.session_id]
    for state in ("RESETTING", "OBSERVE", "CHECK_FINISH", "PLAN_NEXT_GRASP", "HANDOVER", "DONE"):
        assert state in names, (state, names)
    assert all(p.alive() for p in procs.values())


def test_cancel_aborts_then_a_new_session_runs(graph, tmp_path):
    procs, c = graph
    r = c.start(E2E_OBJECT, tmp_path / "cancelled")
    assert r.accepted, r.message
    c.wait_for_views(r.session_id, 1, timeout=120)  # something to save
    cancel = c.cancel()
    assert cancel.success, cancel.message
    res = c.wait_result(r.session_id, timeout=60)
    assert res.status == "ABORTED" and "cancel" in res.detail
    assert (tmp_path / "cancelled" / "summary.json").exists()
    assert (tmp_path / "cancelled" / "model.ply").exists(), "partial model not saved"
    assert not c.cancel().success  # idle again
    again = c.start(E2E_OBJECT, tmp_path / "again")
    assert again.accepted, again.message
    c.wait_state(again.session_id, {"OBSERVE"}, timeout=120)
    c.cancel()
    c.wait_result(again.session_id, timeout=60)


def test_killing_the_sim_aborts_within_10_s_with_a_partial_model(graph, tmp_path):
    procs, c = graph
    out = tmp_path / "killed"
    r = c.start(E2E_OBJECT, out)
    assert r.accepted, r.message
    c.wait_for_views(r.session_id, 1, timeout=180)
    os.killpg(procs["regrasp_sim"].pid, signal.SIGKILL)
    killed_at = time.monotonic()
    aborted = c.wait_state(r.session_id, {"ABORTED"}, timeout=30)
    assert time.monotonic() - killed_at <= 10.0, "abort took longer than 10 s"
    assert "regrasp_sim" in aborted.detail or "sim" in aborted.detail
    res = c.wait_result(r.session_id, timeout=60)
    assert res.status == "ABORTED"
    assert (out / "model.ply").exists(), "partial model not saved"
    assert procs["regrasp_executive"].alive() and procs["regrasp_perception"].alive()


def _processes_with(text: str) -> list[int]:
    """Pids whose command line contains `text`."""
    out = []
    for d in os.listdir("/proc"):
        try:
            with open(f"/proc/{d}/cmdline", "rb") as f:
                if text.encode() in f.read():
                    out.append(int(d))
        except (OSError, ValueError):
            continue
    return out


def test_a_killed_executive_takes_its_bag_recorder_along(graph, tmp_path):
    """The recorder runs in its own session (a Ctrl-C of the graph must not cut the bag
    short), but a SIGKILLed executive -- a runner that gave up waiting -- must not leave it
    recording on: it gets SIGINT, closes the bag and exits."""
    procs, c = graph
    out = tmp_path / "recorded"
    r = c.start(E2E_OBJECT, out)
    assert r.accepted, r.message
    c.wait_for_views(r.session_id, 1, timeout=180)
    bag = str(out / "bag")
    recorders = _processes_with(bag)
    assert recorders, "no recorder process while the session records"
    os.killpg(procs["regrasp_executive"].pid, signal.SIGKILL)
    try:
        wait_for(lambda: not _processes_with(bag), 20, what="the recorder to exit after its executive died")
    finally:
        for pid in _processes_with(bag):
            os.kill(pid, signal.SIGKILL)
    assert any((out / "bag").glob("*.mcap")), "the bag was not written"


def test_grasp_failures_are_detected_and_the_session_completes(run_node, ros_node, tmp_path):
    """Paper Fig. 7: some handover closings fail (the sim's failure injection makes the
    fingers slide off); the executive sees the fingers close on nothing, opens, backs off,
    tries the next candidate, and still finishes."""
    procs, c = connect(start_graph(run_node, tmp_path / "results",
                                   sim_params={"grasp_failure_rate": 0.6, "grasp_failure_seed": 1}), ros_node)
    out = tmp_path / "failures"
    r = c.start(FAILURE_OBJECT, out, seed=0)
    assert r.accepted, r.message
    res = c.wait_result(r.session_id, timeout=900)
    summary = json.loads((out / "summary.json").read_text())
    assert res.status == "DONE", f"{res.status}: {res.detail}"
    assert summary["grasp_failures"] >= 1 and summary["regrasps"] >= 1
    assert summary["coverage"] >= 0.85
    # The failure was seen as one (the status said so while handing over), and a handover
    # succeeded after it: the session went on observing from the new grasp.
    details = [st.detail for st in c.statuses if st.session_id == r.session_id]
    assert any(d.startswith("grasp failure with candidate") for d in details), details
    states = [t["to"] for t in summary["transitions"]]
    assert "OBSERVE" in states[states.index("HANDOVER") + 1:], states
