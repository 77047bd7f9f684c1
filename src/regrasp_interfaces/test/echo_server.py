"""A separate process that serves every regrasp interface and echoes what it got.

Services answer with message = sha256 of the serialized request; topics
/echo/<Msg> are republished on /echo/<Msg>/back; the action sends one feedback and
returns error_string = sha256 of the goal.
"""
import sys

import rclpy
from rclpy.action import ActionServer
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from interface_fixtures import ACTIONS, MSGS, SRVS, digest, interface  # noqa: E402


def main():
    rclpy.init()
    node = rclpy.create_node("regrasp_echo_server")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    keep = []
    for name in MSGS:
        t = interface("msg", name)
        pub = node.create_publisher(t, f"/echo/{name}/back", qos)
        keep.append(node.create_subscription(t, f"/echo/{name}", lambda m, p=pub: p.publish(m), qos))
    for name in SRVS:
        t = interface("srv", name)

        def serve(req, resp):
            resp.message = digest(req)
            return resp
        keep.append(node.create_service(t, f"/echo/{name}", serve))
    for name in ACTIONS:
        t = interface("action", name)

        def execute(goal_handle, t=t):
            fb = t.Feedback()
            fb.progress = 0.5
            goal_handle.publish_feedback(fb)
            goal_handle.succeed()
            result = t.Result()
            result.error_string = digest(goal_handle.request)
            return result
        keep.append(ActionServer(node, t, f"/echo/{name}", execute))
    node.get_logger().info("echo server ready")
    executor = MultiThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
