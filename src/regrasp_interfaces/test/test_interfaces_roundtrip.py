"""Every custom message, service and action crosses a process boundary over DDS intact."""
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from interface_fixtures import ACTIONS, MSGS, SRVS, digest, fill, interface  # noqa: E402
from regrasp_testing import NodeProcess, call_service, wait_for  # noqa: E402

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def echo_server(tmp_path_factory):
    log = tmp_path_factory.mktemp("echo") / "echo.log"
    with open(log, "w") as f:
        proc = subprocess.Popen([sys.executable, str(Path(__file__).parent / "echo_server.py")],
                                stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
    yield proc
    NodeProcess.kill_group(proc)


def test_every_type_builds_with_documented_fields():
    for kind, names in (("msg", MSGS), ("srv", SRVS), ("action", ACTIONS)):
        for name in names:
            t = interface(kind, name)
            parts = [t] if kind == "msg" else (
                [t.Request, t.Response] if kind == "srv" else [t.Goal, t.Result, t.Feedback])
            for p in parts:
                m = fill(p())
                assert m.get_fields_and_field_types(), f"{kind}/{name} has no fields"
                assert digest(m) != digest(p()), f"{kind}/{name}: filled equals default"


@pytest.mark.parametrize("name", MSGS)
def test_message_roundtrip(echo_server, ros_node, name):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    t = interface("msg", name)
    sent = fill(t(), seed=3)
    got = []
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = ros_node.create_publisher(t, f"/echo/{name}", qos)
    ros_node.create_subscription(t, f"/echo/{name}/back", got.append, qos)
    deadline = time.monotonic() + 30
    while not got and time.monotonic() < deadline:
        assert echo_server.poll() is None, "echo server died"
        if pub.get_subscription_count() > 0:
            pub.publish(sent)
        rclpy.spin_once(ros_node, timeout_sec=0.2)
    assert got, f"{name} did not come back"
    assert digest(got[0]) == digest(sent)


@pytest.mark.parametrize("name", SRVS)
def test_service_roundtrip(echo_server, ros_node, name):
    t = interface("srv", name)
    req = fill(t.Request(), seed=5)
    client = ros_node.create_client(t, f"/echo/{name}")
    resp = call_service(ros_node, client, req, timeout=30)
    assert isinstance(resp, t.Response)
    assert resp.message == digest(req)


@pytest.mark.parametrize("name", ACTIONS)
def test_action_roundtrip(echo_server, ros_node, name):
    import rclpy
    from rclpy.action import ActionClient

    t = interface("action", name)
    goal = fill(t.Goal(), seed=9)
    client = ActionClient(ros_node, t, f"/echo/{name}")
    assert client.wait_for_server(timeout_sec=30), "action server not available"
    feedback = []
    send = client.send_goal_async(goal, feedback_callback=lambda fb: feedback.append(fb.feedback))
    rclpy.spin_until_future_complete(ros_node, send, timeout_sec=30)
    handle = send.result()
    assert handle is not None and handle.accepted
    res = handle.get_result_async()
    rclpy.spin_until_future_complete(ros_node, res, timeout_sec=30)
    assert res.done()
    assert res.result().result.error_string == digest(goal)
    wait_for(lambda: (rclpy.spin_once(ros_node, timeout_sec=0.1), bool(feedback))[1], 5, what="feedback")
    assert feedback[0].progress == pytest.approx(0.5)
