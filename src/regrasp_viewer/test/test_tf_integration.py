"""Over real DDS (sim, perception and the state publisher as processes): /tf and
/tf_static carry every link of the robot and the `object` frame, stamped in the sim's
clock, and the object frame composed from /tf agrees with the pose perception used for the
view (holding hand x inv(hand_in_object)) to 1 mm over the object's extent.

The message type is tf2_msgs/TFMessage: the distribution's where it has one, else
compat/tf2_msgs built by scripts/setup.sh with the same definition."""
import numpy as np
import pytest

pytestmark = pytest.mark.integration

rclpy = pytest.importorskip("rclpy")
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

from regrasp_interfaces.srv import AddView, Capture, ResetModel, ResetSim  # noqa: E402
from regrasp_testing import call_service, package_config, wait_for  # noqa: E402

ARM = "left"


def test_tf_carries_the_robot_and_the_object_frame_perception_uses(run_node, ros_node):
    from regrasp_perception import conversions as pconv
    from regrasp_common.core.robot import HAND_FRAME
    from regrasp_common.core.robot_model import RobotModel
    from regrasp_viewer import conversions as conv
    from regrasp_viewer.core.robot_state import compose, urdf_links

    run_node("regrasp_sim", "sim_node", params_file=package_config("regrasp_sim", "sim.yaml"))
    run_node("regrasp_perception", "perception_node",
             params_file=package_config("regrasp_perception", "perception.yaml"))
    run_node("regrasp_viewer", "state_publisher_node",
             params_file=package_config("regrasp_viewer", "state_publisher.yaml"))
    node = ros_node
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got = {"tf": [], "static": {}}
    node.create_subscription(String, "/robot_description", lambda m: got.setdefault("urdf", m.data), latched)
    node.create_subscription(TFMessage, "/tf_static",
                             lambda m: got["static"].update({t.child_frame_id: t for t in m.transforms}), latched)
    node.create_subscription(TFMessage, "/tf", lambda m: got["tf"].append(m),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def spin_until(pred, timeout, what):
        def step():
            rclpy.spin_once(node, timeout_sec=0.05)
            return pred()
        wait_for(step, timeout, interval=0.0, what=what)

    spin_until(lambda: "urdf" in got and got["static"] and got["tf"], 90.0, "/robot_description, /tf_static, /tf")
    urdf = got["urdf"]
    assert 'filename="file:///' in urdf and 'filename="/' not in urdf   # mesh paths are file:// URIs

    r = call_service(node, node.create_client(ResetSim, "/regrasp/sim/reset"),
                     ResetSim.Request(object="mug", holding_arm=ARM, seed=0), timeout=120.0)
    assert r.success, r.message
    identity = pconv.matrix_to_pose_msg(np.eye(4))
    r = call_service(node, node.create_client(ResetModel, "/regrasp/perception/reset"),
                     ResetModel.Request(holding_arm=ARM, hand_in_object=identity), timeout=60.0)
    assert r.success, r.message
    cap = call_service(node, node.create_client(Capture, "/regrasp/sim/capture"), Capture.Request(), timeout=60.0)
    assert cap.success, cap.message
    view = call_service(node, node.create_client(AddView, "/regrasp/perception/add_view"),
                        AddView.Request(cloud=cap.cloud, camera_pose=cap.camera_pose, joint_state=cap.joint_state),
                        timeout=120.0)
    assert view.accepted, view.message
    H = pconv.pose_msg_to_matrix(view.hand_in_object)        # perception's hand in object, after registration
    cloud_stamp = pconv.stamp_to_ns(cap.cloud.header.stamp)

    def object_edge(m):
        return next((t for t in m.transforms if t.child_frame_id == "object"), None)

    def relayed():   # a /tf message carrying perception's object frame for this view
        for m in reversed(got["tf"]):
            t = object_edge(m)
            if t is not None and np.allclose(conv.transform_to_matrix(t), np.linalg.inv(H), atol=1e-6):
                return m
        return None
    spin_until(lambda: relayed() is not None, 30.0, "the object frame of the view on /tf")
    msg = relayed()

    # Every link of the robot: the root plus every child on /tf_static or /tf.
    children = set(got["static"]) | {t.child_frame_id for t in msg.transforms}
    links = set(urdf_links(urdf))
    assert links - {"base_link"} <= children and "rgbd_optical_frame" in children
    assert children - links == {"object"}
    assert object_edge(msg).header.frame_id == HAND_FRAME[ARM]

    # Stamped in the clouds' clock: the sim's, seconds after its start, not the wall clock.
    stamp = pconv.stamp_to_ns(msg.transforms[0].header.stamp)
    assert all(pconv.stamp_to_ns(t.header.stamp) == stamp for t in msg.transforms)
    assert cloud_stamp <= stamp < cloud_stamp + 60 * 10**9

    # The object frame from /tf agrees with the one perception used for the view.
    tree = {c: (t.header.frame_id, conv.transform_to_matrix(t)) for c, t in got["static"].items()}
    tree.update({t.child_frame_id: (t.header.frame_id, conv.transform_to_matrix(t)) for t in msg.transforms})
    T_tf = compose(tree, "object", "base_link")
    robot = RobotModel(urdf)
    q = robot.configuration(list(cap.joint_state.name), list(cap.joint_state.position))
    T_perception = robot.hand_pose(q, ARM) @ np.linalg.inv(H)
    extent = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)] + [[0, 0, 0]])
    err = np.linalg.norm((extent @ T_tf[:3, :3].T + T_tf[:3, 3]) - (extent @ T_perception[:3, :3].T
                                                                    + T_perception[:3, 3]), axis=1)
    assert err.max() < 1e-3, f"object frame on /tf is {err.max() * 1000:.2f} mm from perception's"
