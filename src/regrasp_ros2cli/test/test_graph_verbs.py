"""`ros2 service|param|topic` against a real node (perception, alone): the answers are the
node's, in ros2cli's output format."""
import subprocess

import pytest

from regrasp_testing import package_config, wait_for

pytestmark = pytest.mark.integration


def ros2(*args, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def perception(run_node):
    node = run_node("regrasp_perception", "perception_node",
                    params_file=package_config("regrasp_perception", "perception.yaml"))
    wait_for(lambda: "waiting for /robot_description" in node.log(), 120, what="perception to start")
    return node


def test_service_and_param_verbs_reach_the_node(perception):
    listed = ros2("service", "list", "--spin-time", "2")
    assert "/regrasp/perception/check_finish" in listed.stdout.split(), listed.stdout
    assert ros2("service", "type", "/regrasp/perception/check_finish", "--spin-time", "2").stdout.strip() == \
        "regrasp_interfaces/srv/CheckFinish"
    call = ros2("service", "call", "/regrasp/perception/check_finish", "regrasp_interfaces/srv/CheckFinish",
                "{threshold: 0.1}")
    assert call.returncode == 0, call.stderr
    assert "regrasp_interfaces.srv.CheckFinish_Request(threshold=0.1" in call.stdout
    assert "response:\nregrasp_interfaces.srv.CheckFinish_Response(finished=False" in call.stdout
    assert "no robot model yet" in call.stdout   # the node's own answer: it has no robot yet

    assert ros2("param", "get", "/regrasp_perception", "voxel_size").stdout.strip() == "Double value is: 0.003"
    assert "  publish_model" in ros2("param", "list", "/regrasp_perception").stdout.splitlines()
    s = ros2("param", "set", "/regrasp_perception", "publish_model", "false")
    assert s.stdout.startswith("Set parameter successful"), s.stdout + s.stderr
    assert ros2("param", "get", "/regrasp_perception", "publish_model").stdout.strip() == "Boolean value is: False"
    d = ros2("param", "describe", "/regrasp_perception", "follow_recording").stdout
    assert d.startswith("Parameter name: follow_recording\n  Type: boolean\n") and "Read only: true" in d, d
    bad = ros2("service", "call", "/regrasp/perception/check_finish", "regrasp_interfaces/srv/CheckFinish",
               "{treshold: 0.1}")
    assert bad.returncode != 0 and "treshold" in (bad.stdout + bad.stderr)


def test_topic_verbs(ros_node):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = ros_node.create_publisher(String, "/regrasp_test/latched", latched)
    pub.publish(String(data="hello"))
    echo = ros2("topic", "echo", "/regrasp_test/latched", "--once")
    assert echo.returncode == 0 and echo.stdout == "data: hello\n---\n", echo.stdout + echo.stderr
    info = ros2("topic", "info", "/regrasp_test/latched", "--spin-time", "2")
    assert info.stdout.splitlines()[:2] == ["Type: std_msgs/msg/String", "Publisher count: 1"], info.stdout
    assert "/regrasp_test/latched [std_msgs/msg/String]" in ros2("topic", "list", "-t", "--spin-time", "2").stdout
