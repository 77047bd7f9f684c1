"""perception_node as a separate process, over DDS: the services of CONVENTIONS.md,
bad input answered clearly with the node still running, and the recording topics
rebuilding the node's model offline (rebuild_model executable) to < 0.5 mm Chamfer."""
import subprocess
import time

import numpy as np
import pytest

pytestmark = pytest.mark.integration

rclpy = pytest.importorskip("rclpy")
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState, PointCloud2  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from regrasp_interfaces.srv import AddView, CheckFinish, CommitGrasp, ResetModel, SaveModel  # noqa: E402
from regrasp_perception import conversions as conv  # noqa: E402
from regrasp_perception import recording  # noqa: E402
from regrasp_testing import call_service, executable, package_config, wait_for  # noqa: E402

CAM = "rgbd_optical_frame"
SRV = "/regrasp/perception/"


@pytest.fixture(scope="module")
def captures(box_scene, box_two_grasps):
    s = box_two_grasps
    return dict(urdf=box_scene.urdf, names=box_scene.names, first=s.first, second=s.second, q_h=s.q_h)


class Recorder:
    """Raw subscriptions to the recording topics, written to an MCAP bag with rosbags."""

    TOPICS = {recording.VIEW_CLOUD_TOPIC: ("sensor_msgs/msg/PointCloud2", PointCloud2),
              recording.VIEW_JOINT_STATE_TOPIC: ("sensor_msgs/msg/JointState", JointState),
              recording.EVENTS_TOPIC: ("std_msgs/msg/String", String),
              recording.ROBOT_DESCRIPTION_TOPIC: ("std_msgs/msg/String", String)}

    def __init__(self, node):
        self.got = []
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for topic, (_, typ) in self.TOPICS.items():
            node.create_subscription(typ, topic, lambda raw, t=topic: self.got.append((t, time.time_ns(), raw)),
                                     latched if topic == recording.ROBOT_DESCRIPTION_TOPIC else qos, raw=True)

    def count(self, topic):
        return sum(1 for t, _, _ in self.got if t == topic)

    def write(self, path):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
        ts = get_typestore(Stores.ROS2_JAZZY)
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            con = {t: w.add_connection(t, m, typestore=ts) for t, (m, _) in self.TOPICS.items()}
            for topic, stamp, raw in self.got:
                w.write(con[topic], stamp, raw)


def js_msg(names, positions, stamp=None):
    m = JointState(name=list(names), position=[float(p) for p in positions])
    if stamp is not None:
        m.header.stamp = stamp
    return m


SAME = object()


def view_request(cap, names, stamp_s, frame=CAM, pts=None, cols=SAME):
    from builtin_interfaces.msg import Time
    req = AddView.Request()
    stamp = Time(sec=stamp_s, nanosec=0)
    req.cloud = conv.arrays_to_cloud(cap.points if pts is None else pts, cap.colors if cols is SAME else cols,
                                     frame, stamp)
    req.joint_state = js_msg(names, cap.positions + 0.001, stamp)
    return req


def test_services_over_dds(run_node, ros_node, captures, tmp_path):
    node = run_node("regrasp_perception", "perception_node",
                    params_file=package_config("regrasp_perception", "perception.yaml"))
    rec = Recorder(ros_node)
    clients = {n: ros_node.create_client(t, SRV + n) for n, t in (
        ("reset", ResetModel), ("add_view", AddView), ("commit_grasp", CommitGrasp),
        ("check_finish", CheckFinish), ("save_model", SaveModel))}
    call = lambda name, req: call_service(ros_node, clients[name], req, timeout=60)

    # Before the robot description: a clear refusal, not a crash. (The first call is
    # retried: a response sent before DDS has matched the client's reader can be lost.)
    for _ in range(6):
        try:
            r = call_service(ros_node, clients["reset"], ResetModel.Request(holding_arm="left"), timeout=10)
            break
        except TimeoutError:
            continue
    assert not r.success and "robot_description" in r.message
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    desc = ros_node.create_publisher(String, "/robot_description", latched)
    desc.publish(String(data=captures["urdf"]))

    def ready():
        rclpy.spin_once(ros_node, timeout_sec=0.1)
        req = ResetModel.Request(holding_arm="left")
        req.hand_in_object.orientation.w = 1.0
        return call("reset", req).success
    wait_for(ready, 60, what="perception_node to build its robot model")
    names = captures["names"]

    for i, cap in enumerate(captures["first"]):
        r = call("add_view", view_request(cap, names, 100 + i))
        assert r.accepted, r.message
    n_model = r.points_in_model
    assert n_model > 1000 and r.points_in_grasp == n_model
    # The holding hand's pose in the object frame (= that hand's frame at the first grasp,
    # refined by registration: millimeters and a fraction of a degree off the identity).
    h = r.hand_in_object
    assert abs(h.orientation.w) > 0.999 and np.linalg.norm([h.position.x, h.position.y, h.position.z]) < 0.01

    bad = captures["first"][0]
    for what, req in {
        "empty": view_request(bad, names, 200, pts=np.empty((0, 3)), cols=np.empty((0, 3))),
        "nan": view_request(bad, names, 201, pts=np.full_like(bad.points, np.nan)),
        "colorless": view_request(bad, names, 202, cols=None),
        "wrong frame": view_request(bad, names, 203, frame="object"),
        "shifted 5 cm": view_request(bad, names, 204, pts=bad.points + [0.05, 0, 0]),
    }.items():
        r = call("add_view", req)
        assert not r.accepted and r.message.startswith("view rejected"), (what, r.message)
        assert r.points_in_model == n_model, what
    bad_req = view_request(bad, names, 205)
    bad_req.joint_state = js_msg(["no_such_joint"], [0.0])
    r = call("add_view", bad_req)
    assert not r.accepted and "lacks" in r.message
    assert node.alive()

    f = call("check_finish", CheckFinish.Request(threshold=0.1))
    assert not f.finished and f.update_ratio == pytest.approx(1.0) and f.model_voxels == n_model
    r = call("commit_grasp", CommitGrasp.Request(handover_joint_state=js_msg(names, captures["q_h"] + 0.001),
                                                 new_arm="left"))
    assert not r.success and "already holds" in r.message
    r = call("commit_grasp", CommitGrasp.Request(handover_joint_state=js_msg(names, captures["q_h"] + 0.001),
                                                 new_arm="right"))
    assert r.success, r.message
    for i, cap in enumerate(captures["second"]):
        r = call("add_view", view_request(cap, names, 300 + i))
        assert r.accepted, r.message
    f = call("check_finish", CheckFinish.Request(threshold=0.5))
    assert 0.0 < f.update_ratio < 1.0

    r = call("save_model", SaveModel.Request(path="/etc/hostname/model.ply", with_mesh=False))
    assert not r.success and "save failed" in r.message
    online = tmp_path / "online.ply"
    r = call("save_model", SaveModel.Request(path=str(online), with_mesh=True))
    assert r.success and online.is_file() and r.mesh_path.endswith("online_mesh.ply"), r.message
    assert node.alive()

    # Everything that changed the model was published on the recording topics.
    n_views = 3 + 5 + 1 + 2
    wait_for(lambda: (rclpy.spin_once(ros_node, timeout_sec=0.1) or True)
             and rec.count(recording.VIEW_CLOUD_TOPIC) >= n_views
             and rec.count(recording.EVENTS_TOPIC) >= 1 + n_views + 1, 30,
             what=f"recording topics ({rec.count(recording.VIEW_CLOUD_TOPIC)} clouds, "
                  f"{rec.count(recording.EVENTS_TOPIC)} events so far)")
    bag = tmp_path / "session"
    rec.write(bag)
    out = tmp_path / "offline.ply"
    exe = executable("regrasp_perception", "rebuild_model")
    p = subprocess.run([str(exe), "--bag", str(bag), "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "warning" not in p.stderr, p.stderr
    import open3d as o3d
    from regrasp_common.core.metrics import chamfer_l1
    a = np.asarray(o3d.io.read_point_cloud(str(online)).points)
    b = np.asarray(o3d.io.read_point_cloud(str(out)).points)
    assert len(a) == r.points and chamfer_l1(a, b) < 0.0005
