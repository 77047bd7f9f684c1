"""Integration: sim_node as its own process, driven over DDS like the other nodes do."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.integration

rclpy = pytest.importorskip("rclpy")


def _client_types():
    from regrasp_interfaces.action import ExecuteTrajectory
    from regrasp_interfaces.srv import Capture, Gripper, ResetSim
    return ExecuteTrajectory, Capture, Gripper, ResetSim


def _observer_picture(msg) -> np.ndarray:
    assert msg.encoding == "rgb8" and msg.header.frame_id == "base_link"
    return np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.width, 3)


def _send_goal(node, client, goal, timeout=60.0):
    assert client.wait_for_server(timeout_sec=30.0), "trajectory action server not available"
    fut = client.send_goal_async(goal)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
    handle = fut.result()
    assert handle is not None and handle.accepted
    res = handle.get_result_async()
    rclpy.spin_until_future_complete(node, res, timeout_sec=timeout)
    assert res.done(), "no trajectory result in time"
    return res.result().result


def test_sim_node_over_dds(run_node, ros_node):
    from regrasp_testing import call_service, package_config, wait_for
    from rclpy.action import ActionClient
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import CameraInfo, Image, JointState
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from builtin_interfaces.msg import Duration

    from regrasp_common.conversions import cloud_to_arrays
    from regrasp_sim import conversions as conv

    ExecuteTrajectory, Capture, Gripper, ResetSim = _client_types()
    sim = run_node("regrasp_sim", "sim_node", params_file=package_config("regrasp_sim", "sim.yaml"),
                   params={"image_rate": 2.0})
    node = ros_node
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got = {}
    node.create_subscription(String, "/robot_description", lambda m: got.setdefault("urdf", m.data), latched)
    node.create_subscription(JointState, "/joint_states", lambda m: got.__setitem__("js", m), 10)
    node.create_subscription(String, "/regrasp/sim/ground_truth/mesh_path",
                             lambda m: got.__setitem__("mesh", m.data), latched)
    node.create_subscription(PoseStamped, "/regrasp/sim/ground_truth/object_pose",
                             lambda m: got.__setitem__("gt", m), 10)
    node.create_subscription(JointState, "/regrasp/sim/ground_truth/joint_states",
                             lambda m: got.__setitem__("gt_js", m), 10)
    node.create_subscription(CameraInfo, "/regrasp/sim/camera/camera_info", lambda m: got.__setitem__("info", m), 2)
    node.create_subscription(Image, "/regrasp/sim/camera/depth/image_raw", lambda m: got.__setitem__("depth", m), 2)
    clocks = []
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec + m.clock.nanosec * 1e-9), 10)
    stamp = lambda m: (m.header.stamp.sec, m.header.stamp.nanosec)   # noqa: E731
    js_stamps, wrenches = set(), {"left": [], "right": []}
    node.create_subscription(JointState, "/joint_states", lambda m: js_stamps.add(stamp(m)), 10)
    for arm, seen in wrenches.items():
        node.create_subscription(WrenchStamped, f"/wrist_ft/{arm}", seen.append, 10)

    def spin_until(pred, timeout, what):
        def step():
            rclpy.spin_once(node, timeout_sec=0.05)
            return pred()
        wait_for(step, timeout, interval=0.0, what=what)

    spin_until(lambda: "urdf" in got and "js" in got, 60.0, "robot_description and joint_states")
    assert "<robot" in got["urdf"] and "rgbd_optical_frame" in got["urdf"]
    assert "arm_left_1_joint" in got["js"].name

    reset = node.create_client(ResetSim, "/regrasp/sim/reset")
    capture = node.create_client(Capture, "/regrasp/sim/capture")
    gripper = node.create_client(Gripper, "/regrasp/sim/gripper")
    action = ActionClient(node, ExecuteTrajectory, "/regrasp/sim/execute_trajectory")

    # A bad object is refused by name; the sim keeps running.
    bad = call_service(node, reset, ResetSim.Request(object="/nonexistent/thing.stl", holding_arm="left"))
    assert not bad.success and "/nonexistent/thing.stl" in bad.message

    res = call_service(node, reset, ResetSim.Request(object="mug", holding_arm="right", seed=2))
    assert res.success, res.message
    assert res.grasp.arm == "right" and 0.0 < res.grasp.width < 0.085
    assert 0.0 < res.object_diagonal < 0.31 and res.object_mass > 0
    spin_until(lambda: "mesh" in got and "gt" in got, 10.0, "ground truth")
    assert got["mesh"].endswith("mug.ply") and got["gt"].header.frame_id == "base_link"
    # The true joint positions: the measured ones are off by the encoder error, never by much.
    spin_until(lambda: "gt_js" in got and "js" in got, 10.0, "true joint states")
    true_q = dict(zip(got["gt_js"].name, got["gt_js"].position))
    meas_q = dict(zip(got["js"].name, got["js"].position))
    assert set(true_q) == set(meas_q)
    arm_err = [abs(true_q[n] - meas_q[n]) for n in meas_q if n.startswith("arm_right")]
    assert 0.0 < max(arm_err) < 0.05
    # Each wrist's F/T sensor, in its link's frame, stamped as the joint states it comes with;
    # the holding hand weighs the mug (the arm is still after a reset; 20 samples: +-7 g).
    from regrasp_common.conversions import wrench_msg_to_arrays
    from regrasp_common.core.robot_model import RobotModel
    from regrasp_common.core.wrist_load import WristLoadModel
    for seen in wrenches.values():
        seen.clear()
    spin_until(lambda: min(map(len, wrenches.values())) >= 20, 20.0, "wrist wrenches")
    for arm, seen in wrenches.items():
        assert {m.header.frame_id for m in seen} == {f"wrist_{arm}_ft_link"}
        assert stamp(seen[0]) in js_stamps
    scale = WristLoadModel(RobotModel(got["urdf"]))
    for arm, mass in (("right", res.object_mass), ("left", 0.0)):
        f, t = np.mean([wrench_msg_to_arrays(m) for m in wrenches[arm][-20:]], axis=0)
        assert scale.load(arm, got["js"].name, got["js"].position, f, t).mass == pytest.approx(mass, abs=0.04), arm
    spin_until(lambda: "info" in got and "depth" in got and len(clocks) > 20, 20.0, "images and /clock")
    assert got["info"].header.frame_id == "rgbd_optical_frame" and got["info"].k[0] > 0
    assert got["depth"].encoding == "32FC1" and np.all(np.diff(clocks) >= 0) and clocks[-1] > clocks[0]

    cap = call_service(node, capture, Capture.Request(max_range=0.0))
    assert cap.success, cap.message
    pts, cols = cloud_to_arrays(cap.cloud)
    assert cap.cloud.header.frame_id == "rgbd_optical_frame" and cap.camera_pose.header.frame_id == "base_link"
    assert len(pts) > 2000 and np.all(np.isfinite(pts)) and cols.std() * 255 > 5
    assert len(cap.joint_state.name) == 18

    # A 1 s move of the holding arm's wrist, then an invalid goal naming its joint.
    names = ["arm_right_7_joint", "head_2_joint"]
    i = list(got["js"].name).index("arm_right_7_joint")
    q7 = got["js"].position[i]
    traj = JointTrajectory(joint_names=names, points=[
        JointTrajectoryPoint(positions=[q7 + 0.2, 0.1], time_from_start=Duration(sec=1))])
    result = _send_goal(node, action, ExecuteTrajectory.Goal(trajectory=traj, timeout=1.0, abort_on_collision=True))
    assert result.error_code == ExecuteTrajectory.Result.SUCCESSFUL, result.error_string
    assert result.final_tracking_error < 0.02 and result.duration >= 1.0

    bad_traj = JointTrajectory(joint_names=["arm_right_9_joint"], points=[
        JointTrajectoryPoint(positions=[0.0], time_from_start=Duration(sec=1))])
    result = _send_goal(node, action, ExecuteTrajectory.Goal(trajectory=bad_traj))
    assert result.error_code == ExecuteTrajectory.Result.INVALID_JOINTS and "arm_right_9_joint" in result.error_string
    nan_traj = JointTrajectory(joint_names=names, points=[
        JointTrajectoryPoint(positions=[math.nan, 0.0], time_from_start=Duration(sec=1))])
    result = _send_goal(node, action, ExecuteTrajectory.Goal(trajectory=nan_traj))
    assert result.error_code == ExecuteTrajectory.Result.INVALID_GOAL and "NaN" in result.error_string

    # Gripper: the holding hand stalls on the mug; the empty hand closes fully.
    held = call_service(node, gripper, Gripper.Request(arm="right", target=-0.96))
    empty = call_service(node, gripper, Gripper.Request(arm="left", target=-0.96))
    assert held.success and empty.success
    assert held.stalled and not empty.stalled
    assert abs(empty.measured_position + 0.96) < 0.05 < abs(held.measured_position + 0.96)
    refused = call_service(node, gripper, Gripper.Request(arm="middle", target=-0.5))
    assert not refused.success and "middle" in refused.message

    # The observer's picture: the node's default view and size, or the request's; a view it
    # cannot take is refused by name and the node keeps running.
    from regrasp_interfaces.srv import RenderObserver
    observer = node.create_client(RenderObserver, "/regrasp/sim/render_observer")
    pic = call_service(node, observer, RenderObserver.Request())
    assert pic.success, pic.message
    img = _observer_picture(pic.image)
    assert img.shape == (480, 640, 3) and img.std() > 20 and pic.image.header.stamp.sec + \
        pic.image.header.stamp.nanosec > 0
    small = call_service(node, observer, RenderObserver.Request(width=160, height=120, azimuth=160.0,
                                                                elevation=-30.0, distance=1.5))
    assert small.success and _observer_picture(small.image).shape == (120, 160, 3)
    bad_view = call_service(node, observer, RenderObserver.Request(elevation=95.0, distance=1.0))
    assert not bad_view.success and "elevation" in bad_view.message

    # Still holding after all that; the node is alive.
    cap2 = call_service(node, capture, Capture.Request(max_range=1.0))
    assert cap2.success and len(cloud_to_arrays(cap2.cloud)[0]) > 2000
    assert sim.alive()


def test_clock_rate_zero_is_refused_at_start(run_node):
    """A rate of 0 would divide by zero in the physics thread: the node refuses it at once."""
    from regrasp_testing import package_config, wait_for

    sim = run_node("regrasp_sim", "sim_node", params_file=package_config("regrasp_sim", "sim.yaml"),
                   params={"clock_rate": 0.0})
    wait_for(lambda: not sim.alive(), 60.0, what="sim_node to exit")
    assert sim.proc.returncode == 2
    line = next((ln for ln in sim.log().splitlines() if "invalid parameters" in ln), "")
    assert "clock_rate" in line and "0.0" in line and "10000" in line, sim.log()


def test_state_keeps_coming_while_a_reset_holds_the_world(run_node, ros_node):
    """The box at seed 1 takes seconds to place and test in the hand: its reset completes, and
    /joint_states keeps arriving meanwhile, so a watcher can tell a busy sim from a dead one."""
    import time

    from geometry_msgs.msg import WrenchStamped
    from regrasp_testing import package_config, wait_for
    from sensor_msgs.msg import JointState

    *_, ResetSim = _client_types()
    run_node("regrasp_sim", "sim_node", params_file=package_config("regrasp_sim", "sim.yaml"))
    arrivals, wrench_arrivals = [], {"left": [], "right": []}
    ros_node.create_subscription(JointState, "/joint_states", lambda m: arrivals.append(time.monotonic()), 10)
    for arm, seen in wrench_arrivals.items():
        ros_node.create_subscription(WrenchStamped, f"/wrist_ft/{arm}",
                                     lambda m, seen=seen: seen.append(time.monotonic()), 10)
    reset = ros_node.create_client(ResetSim, "/regrasp/sim/reset")
    assert reset.wait_for_service(timeout_sec=60.0)

    def spin():
        rclpy.spin_once(ros_node, timeout_sec=0.02)
        return bool(arrivals)
    wait_for(spin, 60.0, interval=0.0, what="/joint_states")
    t0 = time.monotonic()
    future = reset.call_async(ResetSim.Request(object="box", holding_arm="left", seed=1))
    wait_for(lambda: rclpy.spin_once(ros_node, timeout_sec=0.02) or future.done(), 300.0, interval=0.0,
             what="the box's reset")
    t1 = time.monotonic()
    assert future.result().success, future.result().message
    # The heartbeat repeats the state every 0.1-0.3 s; 1 s leaves room for a loaded CPU.
    for topic, times in [("/joint_states", arrivals)] + [(f"/wrist_ft/{a}", t) for a, t in wrench_arrivals.items()]:
        during = [t0] + [t for t in times if t0 <= t <= t1] + [t1]
        gaps = [b - a for a, b in zip(during, during[1:])]
        assert max(gaps) < 1.0, f"{topic} silent for {max(gaps):.1f} s during a {t1 - t0:.1f} s reset"
