"""The project's recorder writes an MCAP rosbag2 that rosbags reads back, custom types included."""
import os
import signal
import subprocess

import pytest

from regrasp_testing import NodeProcess, executable, wait_for

pytestmark = pytest.mark.integration


def test_recorder_roundtrip(tmp_path, ros_node):
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.highlevel import AnyReader
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from regrasp_executive.core.bag import typestore_with_workspace_types
    from regrasp_interfaces.msg import ModelingStatus

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub_desc = ros_node.create_publisher(String, "/robot_description", latched)
    pub_desc.publish(String(data="<robot name='r'/>"))  # latched before the recorder starts
    pub_status = ros_node.create_publisher(ModelingStatus, "/regrasp/status", 10)
    pub_js = ros_node.create_publisher(JointState, "/joint_states", 10)
    bag = tmp_path / "bag"
    with open(tmp_path / "rec.log", "w") as log:
        proc = subprocess.Popen([str(executable("regrasp_executive", "recorder")), "--out", str(bag), "--topics",
                                 "/robot_description", "/regrasp/status", "/joint_states"],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        wait_for(lambda: (rclpy.spin_once(ros_node, timeout_sec=0.1),
                          pub_status.get_subscription_count() > 0 and pub_js.get_subscription_count() > 0)[1],
                 30, what="recorder subscriptions")
        # Our side sees the recorder; its side may not see us yet and would drop what we
        # send. A reader acknowledges only writers it has matched: once a probe on each
        # topic is acknowledged, both sides are matched.
        for pub, probe in ((pub_status, ModelingStatus(detail="probe")), (pub_js, JointState(name=["probe"]))):
            pub.publish(probe)
            assert pub.wait_for_all_acked(Duration(seconds=30)), "the recorder never acknowledged a probe"
        for k in range(5):
            pub_status.publish(ModelingStatus(state=ModelingStatus.STATE_OBSERVE, state_name="OBSERVE",
                                              views_captured=k, detail=f"view {k}"))
            pub_js.publish(JointState(name=["a", "b"], position=[0.1 * k, -0.2 * k]))
        # Acknowledged = received by the recorder: only then may it stop.
        assert pub_status.wait_for_all_acked(Duration(seconds=30)) and pub_js.wait_for_all_acked(Duration(seconds=30))
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(20) == 0, (tmp_path / "rec.log").read_text()
    finally:
        NodeProcess.kill_group(proc)
    assert (bag / "metadata.yaml").exists()
    got = {}
    with AnyReader([bag], default_typestore=typestore_with_workspace_types()) as reader:
        for con, _, raw in reader.messages():
            got.setdefault(con.topic, []).append(reader.deserialize(raw, con.msgtype))
    status = [m for m in got["/regrasp/status"] if m.detail != "probe"]
    joints = [m for m in got["/joint_states"] if list(m.name) != ["probe"]]
    assert [m.views_captured for m in status] == list(range(5))
    assert status[3].detail == "view 3"
    assert list(joints[4].position) == pytest.approx([0.4, -0.8])
    assert got["/robot_description"][0].data == "<robot name='r'/>"
