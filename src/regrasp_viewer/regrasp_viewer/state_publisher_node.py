"""regrasp_viewer state_publisher: the robot's links and the object frame on TF.

robot_state_publisher's job (it is not among the PyPI wheels), with the project's
Pinocchio model: /robot_description + /joint_states -> every URDF joint as a transform,
fixed joints once on /tf_static, the others on /tf stamped with the joint state's stamp
(the sim's clock, the clouds' clock). The `object` frame, as perception keeps it (the
holding hand's frame, registration corrections included; /regrasp/perception/object_frame),
rides along on /tf with the same stamp, child of the holding hand, so RViz places the
model and every marker in frame `object` where the hand holds it.
"""
from __future__ import annotations

import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from . import conversions as conv
from .core.robot_state import RobotState

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)   # tf2_ros' /tf profile

PARAMS = {
    "max_rate": (30.0, "Hz (wall clock); upper bound on /tf messages: joint states arriving faster are "
                       "skipped (TF interpolates between stamps); <= 0 = one per joint state"),
}


class StatePublisher(Node):
    def __init__(self):
        super().__init__("regrasp_state_publisher")
        for k, (v, d) in PARAMS.items():
            self.declare_parameter(k, v, ParameterDescriptor(description=d))
        self.state: RobotState | None = None
        self.object_tf: TransformStamped | None = None
        self._last = 0.0
        self._warned = ""
        self.tf_pub = self.create_publisher(TFMessage, "/tf", TF_QOS)
        self.static_pub = self.create_publisher(TFMessage, "/tf_static", LATCHED)
        self.create_subscription(String, "/robot_description", self._on_description, LATCHED)
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, 10)
        self.create_subscription(TransformStamped, "/regrasp/perception/object_frame", self._on_object, LATCHED)
        self.get_logger().info("waiting for /robot_description")

    def _on_description(self, msg: String) -> None:
        try:
            state = RobotState(msg.data)
        except Exception as exc:  # a bad description must not kill the node; the old one stays
            self.get_logger().error(f"cannot build the robot model from /robot_description: {exc}")
            return
        self.state = state
        stamp = self.get_clock().now().to_msg()
        self.static_pub.publish(TFMessage(transforms=[conv.transform_msg(p, c, T, stamp)
                                                      for p, c, T in state.static_transforms()]))
        self.get_logger().info(f"robot model ready: {len(state.links)} links, {len(state.fixed)} fixed joints "
                               f"on /tf_static, {len(state.moving)} moving on /tf (root {', '.join(state.roots)})")

    def _on_object(self, msg: TransformStamped) -> None:
        try:
            conv.transform_to_matrix(msg)
        except ValueError as exc:
            self.get_logger().warning(f"object frame ignored: {exc}")
            return
        self.object_tf = msg

    def _on_joint_state(self, msg: JointState) -> None:
        if self.state is None:
            return
        rate = float(self.get_parameter("max_rate").value)
        now = time.monotonic()
        if rate > 0 and now - self._last < 1.0 / rate:
            return
        try:
            moving = self.state.moving_transforms(list(msg.name), list(msg.position))
        except ValueError as exc:
            if str(exc) != self._warned:  # once per distinct problem, not at 50 Hz
                self._warned = str(exc)
                self.get_logger().warning(f"joint state ignored: {exc}")
            return
        self._last = now
        out = [conv.transform_msg(p, c, T, msg.header.stamp) for p, c, T in moving]
        if self.object_tf is not None:
            o = self.object_tf
            t = TransformStamped(header=o.header, child_frame_id=o.child_frame_id, transform=o.transform)
            t.header.stamp = msg.header.stamp
            out.append(t)
        self.tf_pub.publish(TFMessage(transforms=out))


def main(args=None):
    rclpy.init(args=args)
    node = StatePublisher()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
