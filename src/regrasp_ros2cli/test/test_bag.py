"""`ros2 bag record|info|play` (whichever `ros2` is on PATH): a bag keeps each topic's
offered QoS, and play republishes a latched topic latched and the rest in order."""
import os
import shutil
import signal
import subprocess
import time

import pytest
import yaml

from regrasp_testing import NodeProcess, wait_for

pytestmark = pytest.mark.integration
STANDIN = "regrasp_ros2cli" in (shutil.which("ros2") or "")


def _spin_until(node, predicate, timeout, what):
    import rclpy
    wait_for(lambda: (rclpy.spin_once(node, timeout_sec=0.05), predicate())[1], timeout, what=what)


def test_record_info_play_keep_the_offered_qos(tmp_path, ros_node):
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    from regrasp_interfaces.msg import ModelingStatus

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub_desc = ros_node.create_publisher(String, "/robot_description", latched)
    pub_desc.publish(String(data="<robot name='r'/>"))  # latched before the recorder starts
    pub_status = ros_node.create_publisher(ModelingStatus, "/regrasp/status", 10)
    pub_clock = ros_node.create_publisher(Clock, "/clock", 10)
    bag = tmp_path / "bag"
    with open(tmp_path / "rec.log", "w") as log:
        rec = subprocess.Popen(["ros2", "bag", "record", "-s", "mcap", "-o", str(bag), "/robot_description",
                                "/regrasp/status", "/clock"], stdout=log, stderr=subprocess.STDOUT,
                               start_new_session=True)
    try:
        _spin_until(ros_node, lambda: all(p.get_subscription_count() > 0 for p in (pub_desc, pub_status, pub_clock)),
                    30, "the recorder's subscriptions")
        for k in range(5):
            pub_status.publish(ModelingStatus(state=ModelingStatus.STATE_OBSERVE, state_name="OBSERVE",
                                              views_captured=k, detail=f"view {k}"))
            pub_clock.publish(Clock())
            rclpy.spin_once(ros_node, timeout_sec=0.05)
        for p in (pub_status, pub_clock):
            assert p.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        os.killpg(rec.pid, signal.SIGINT)
        assert rec.wait(30) == 0, (tmp_path / "rec.log").read_text()
    finally:
        NodeProcess.kill_group(rec)
    ros_node.destroy_publisher(pub_desc)

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(topics) == {"/robot_description", "/regrasp/status", "/clock"}
    qos = topics["/robot_description"]["topic_metadata"]["offered_qos_profiles"]
    qos = yaml.safe_load(qos) if isinstance(qos, str) else qos
    assert [q["durability"] for q in qos] in (["transient_local"], [1])
    assert topics["/regrasp/status"]["message_count"] == 5 and topics["/clock"]["message_count"] == 5

    info = subprocess.run(["ros2", "bag", "info", str(bag)], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    assert "Topic: /clock | Type: rosgraph_msgs/msg/Clock | Count: 5" in info.stdout, info.stdout
    assert "Topic: /robot_description | Type: std_msgs/msg/String | Count: 1" in info.stdout
    if STANDIN:
        line = next(ln for ln in info.stdout.splitlines() if "/robot_description" in ln)
        assert line.endswith("QoS: reliable transient_local"), line

    # A transient-local subscriber matches only a transient-local publisher: receiving the
    # description proves play latched it again; the status messages arrive complete, in order.
    got_desc, got_status = [], []
    ros_node.create_subscription(String, "/robot_description", lambda m: got_desc.append(m.data), latched)
    ros_node.create_subscription(ModelingStatus, "/regrasp/status", lambda m: got_status.append(m.views_captured),
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    # Whichever player runs, its publishers meet our subscriptions over discovery, which
    # takes its time on a loaded machine; looping until one whole pass has arrived makes
    # what is checked (a latched description, the status messages complete and in order)
    # independent of when that happens.
    with open(tmp_path / "play.log", "w") as log:
        play = subprocess.Popen(["ros2", "bag", "play", "--loop", str(bag)], stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
    try:
        _spin_until(ros_node, lambda: got_desc and _has_whole_pass(got_status, 5), 120,
                    "one whole pass of the played messages")
        os.killpg(play.pid, signal.SIGINT)
        assert play.wait(30) == 0, (tmp_path / "play.log").read_text()
    finally:
        NodeProcess.kill_group(play)
    assert set(got_desc) == {"<robot name='r'/>"}
    assert set(got_status) == set(range(5)), got_status


def _has_whole_pass(seq, n):
    return any(seq[i:i + n] == list(range(n)) for i in range(len(seq) - n + 1))
