"""regrasp_sim node: TALOS holding an object in MuJoCo, exposed as a robot would be.

Thin: parameters, messages and threading.  One physics thread steps the world;
service and action callbacks (MultiThreadedExecutor, ReentrantCallbackGroup) take
the same lock before touching MuJoCo, so a capture always sees one consistent
instant and a rejected request leaves the state as it was.
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.action import ActionServer, CancelResponse, GoalResponse  # noqa: E402
from rclpy.callback_groups import ReentrantCallbackGroup  # noqa: E402
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image, JointState  # noqa: E402
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402

from regrasp_common.core import robot as rd  # noqa: E402
from regrasp_interfaces.action import ExecuteTrajectory  # noqa: E402
from regrasp_interfaces.srv import Capture, Gripper, RenderObserver, ResetSim  # noqa: E402
from regrasp_sim import conversions as conv  # noqa: E402
from regrasp_sim.core.objects import ObjectError  # noqa: E402
from regrasp_sim.core.trajectory import TrajectoryError, TrajectoryStatus  # noqa: E402
from regrasp_sim.core.world import OBSERVER_VIEW, SimError, TalosWorld  # noqa: E402
from regrasp_sim.parameter_spec import from_values  # noqa: E402
from regrasp_sim.parameters import PARAMS, SimParams  # noqa: E402
from regrasp_sim.ros_parameters import NodeParameters, node_or_exit  # noqa: E402

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

class SimNode(Node):
    def __init__(self):
        super().__init__("regrasp_sim")
        # Declared from SimParams (parameters.py); a bad value stops the node here with a
        # message naming it. self.p follows accepted run-time changes.
        self.params = NodeParameters(self, PARAMS)
        self.p = p = self.params.values
        cfg = from_values(SimParams, p)
        self.lock = threading.RLock()
        self.world = TalosWorld(rd.talos_urdf(), cfg.physics(), cfg.sensors())
        self.world.set_grasp_failure(float(p["grasp_failure_rate"]), int(p["grasp_failure_seed"]))
        self.gt_dir = Path(p["ground_truth_dir"])
        self.reset_count = 0

        group = ReentrantCallbackGroup()
        self.pub_description = self.create_publisher(String, "/robot_description", LATCHED)
        self.pub_joints = self.create_publisher(JointState, "/joint_states", 10)
        # Each wrist's force/torque sensor, in its link's frame, with the joint states.
        self.pub_wrist_ft = {arm: self.create_publisher(WrenchStamped, f"/wrist_ft/{arm}", 10) for arm in rd.ARMS}
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_color = self.create_publisher(Image, "/regrasp/sim/camera/color/image_raw", 2)
        self.pub_depth = self.create_publisher(Image, "/regrasp/sim/camera/depth/image_raw", 2)
        self.pub_info = self.create_publisher(CameraInfo, "/regrasp/sim/camera/camera_info", 2)
        self.pub_gt_pose = self.create_publisher(PoseStamped, "/regrasp/sim/ground_truth/object_pose", 10)
        # The true joint positions (no encoder noise): with the object pose, where the object
        # really is in each hand -- what a recorded session is checked against offline.
        self.pub_gt_joints = self.create_publisher(JointState, "/regrasp/sim/ground_truth/joint_states", 10)
        self.pub_gt_mesh = self.create_publisher(String, "/regrasp/sim/ground_truth/mesh_path", LATCHED)
        self.pub_description.publish(String(data=rd.with_file_uris(self.world.urdf)))

        self.create_service(ResetSim, "/regrasp/sim/reset", self.on_reset, callback_group=group)
        self.create_service(Capture, "/regrasp/sim/capture", self.on_capture, callback_group=group)
        self.create_service(Gripper, "/regrasp/sim/gripper", self.on_gripper, callback_group=group)
        self.create_service(RenderObserver, "/regrasp/sim/render_observer", self.on_render_observer,
                            callback_group=group)
        self.action = ActionServer(self, ExecuteTrajectory, "/regrasp/sim/execute_trajectory",
                                   execute_callback=self.on_execute, goal_callback=lambda _: GoalResponse.ACCEPT,
                                   cancel_callback=lambda _: CancelResponse.ACCEPT, callback_group=group)
        if float(p["image_rate"]) > 0:
            self.create_timer(1.0 / float(p["image_rate"]), self.publish_images, callback_group=group)

        self._next = {"joints": 0.0, "clock": 0.0, "gt": 0.0}
        self._next_wall = {}
        # The last /clock, /joint_states and wrenches sent, and when the physics loop last ran:
        # the heartbeat repeats them while a reset or a long computation holds the world.
        self._last_state: dict = {}
        self._loop_wall = self._published_wall = time.monotonic()
        self._stop = threading.Event()
        if p["initial_object"]:
            try:
                with self.lock:
                    self._reset(p["initial_object"], p["initial_arm"], None, int(p["initial_seed"]))
            except (SimError, ObjectError) as exc:
                self.get_logger().error(f"initial object not loaded: {exc}")

        self._running = True
        self._physics = threading.Thread(target=self.physics_loop, name="physics", daemon=True)
        self._physics.start()
        self._heartbeat = threading.Thread(target=self.heartbeat_loop, name="heartbeat", daemon=True)
        self._heartbeat.start()
        self.get_logger().info("regrasp_sim ready (MuJoCo %s, timestep %.4f s)" % (
            __import__("mujoco").__version__, self.world.model.opt.timestep))

    # -- physics loop --------------------------------------------------------------------
    def physics_loop(self) -> None:
        chunk = max(int(round(0.01 / self.world.model.opt.timestep)), 1)   # 10 ms of sim per lock
        wall0, sim0, was_busy = time.monotonic(), self.world.time, None
        last = sim0
        while self._running and self.context.ok():
            with self.lock:
                if self.world.time != last:   # a reset or gripper call stepped meanwhile
                    wall0, sim0 = time.monotonic(), self.world.time
                self.world.step(chunk)
                try:
                    self.publish_state()
                except Exception:   # the context went down (SIGINT/SIGTERM) while stepping
                    if self.context.ok():
                        raise
                    break
                busy = self.world.busy
                now = last = self.world.time
            self._loop_wall = time.monotonic()
            rtf = float(self.p["busy_real_time_factor"] if busy else self.p["idle_real_time_factor"])
            if busy != was_busy or now < sim0:
                wall0, sim0, was_busy = time.monotonic(), now, busy
            if rtf > 0:
                ahead = (now - sim0) / rtf - (time.monotonic() - wall0)
                if ahead > 0:
                    time.sleep(min(ahead, 0.05))
            else:
                time.sleep(0)   # let callbacks take the lock

    # Longer than this without a physics step (wall s), the heartbeat repeats the last state.
    HEARTBEAT_AFTER = 0.2

    def heartbeat_loop(self) -> None:
        """While the world is held (a reset of many seconds, a render), repeat the last
        /clock, /joint_states and wrist wrenches, stamps unchanged: a listener sees a sim that
        is alive but whose time stands still, not one that is gone. Never takes the lock."""
        while not self._stop.wait(self.HEARTBEAT_AFTER / 2):
            if not self.context.ok():
                return
            now = time.monotonic()
            if min(now - self._loop_wall, now - self._published_wall) < self.HEARTBEAT_AFTER:
                continue
            try:
                for pub, msg in list(self._last_state.items()):
                    pub.publish(msg)
            except Exception:   # the context went down meanwhile
                if self.context.ok():
                    raise
                return

    def _due(self, key: str, now: float, rate: float, force: bool) -> bool:
        """Due in sim time, and not more often than max_publish_rate_wall in wall time."""
        wall = time.monotonic()
        if not force and (now < self._next[key] or wall < self._next_wall.get(key, 0.0)):
            return False
        self._next[key] = now + 1.0 / rate
        self._next_wall[key] = wall + 1.0 / float(self.p["max_publish_rate_wall"])
        return True

    def publish_state(self, force: bool = False) -> None:
        """Clock, joint states, ground truth when due. Caller holds the lock."""
        now = self.world.time
        if self._due("clock", now, float(self.p["clock_rate"]), force):
            self._publish_kept(self.pub_clock, Clock(clock=conv.time_msg(now)))
        if self._due("joints", now, float(self.p["joint_state_rate"]), force):
            names, q, v, e = self.world.measured_joint_state()
            self._publish_kept(self.pub_joints, conv.joint_state_msg(names, q, v, e, now))
            for arm, (f, t) in self.world.wrist_wrenches().items():
                self._publish_kept(self.pub_wrist_ft[arm], conv.wrench_stamped_msg(f, t, rd.WRIST_FT_FRAME[arm], now))
        if self.world.obj is not None and self._due("gt", now, float(self.p["ground_truth_rate"]), force):
            self.pub_gt_pose.publish(conv.pose_stamped(self.world.object_pose(), rd.BASE_FRAME, now))
            names, _, v, e = self.world.measured_joint_state()
            self.pub_gt_joints.publish(conv.joint_state_msg(names, self.world.true_positions(), v, e, now))

    def _publish_kept(self, pub, msg) -> None:
        pub.publish(msg)
        self._last_state[pub] = msg
        self._published_wall = time.monotonic()

    def publish_images(self) -> None:
        with self.lock:
            cap = self.world.capture(width=int(self.p["image_width"]), height=int(self.p["image_height"]))
        frame = rd.CAMERA_FRAME
        self.pub_color.publish(conv.rgb_image_msg(cap.rgb, frame, cap.stamp))
        self.pub_depth.publish(conv.depth_image_msg(cap.depth, frame, cap.stamp))
        self.pub_info.publish(conv.camera_info_msg(cap.K, cap.rgb.shape[1], cap.rgb.shape[0], frame, cap.stamp))

    # -- services ------------------------------------------------------------------------
    def _reset(self, obj: str, arm: str, hand_in_object, seed: int):
        grasp = self.world.reset(obj, arm, hand_in_object, seed=seed)
        self.reset_count += 1
        path = self.world.obj.write_mesh(self.gt_dir / f"{os.getpid()}_{self.reset_count}_{self.world.obj.name}.ply")
        self.pub_gt_mesh.publish(String(data=str(path)))
        self.publish_state(force=True)
        return grasp

    def on_reset(self, request: ResetSim.Request, response: ResetSim.Response):
        arm = request.holding_arm or (request.initial_grasp.arm if request.use_given_grasp else "") or "left"
        try:
            G = None
            if request.use_given_grasp:
                if request.initial_grasp.arm and request.initial_grasp.arm != arm:
                    raise SimError(f"initial_grasp.arm '{request.initial_grasp.arm}' differs from "
                                   f"holding_arm '{arm}'")
                G = conv.grasp_from_msg(request.initial_grasp)[1]
            with self.lock:
                grasp = self._reset(request.object, arm, G, int(request.seed))
                obj = self.world.obj
        except (SimError, ObjectError, ValueError) as exc:
            response.success, response.message = False, f"reset failed: {exc}"
            self.get_logger().warn(response.message)
            return response
        response.success = True
        response.message = f"holding '{obj.name}' in the {arm} hand (width {grasp.width * 1000:.0f} mm)"
        response.grasp = conv.grasp_to_msg(arm, grasp.hand_in_object, grasp.width)
        response.object_diagonal, response.object_mass = float(obj.diagonal), float(obj.mass)
        self.get_logger().info(response.message)
        return response

    def on_capture(self, request: Capture.Request, response: Capture.Response):
        if not np.isfinite(request.max_range):
            response.success, response.message = False, "max_range is not a finite number"
            return response
        try:
            with self.lock:
                cap = self.world.capture(max_range=request.max_range if request.max_range > 0 else None)
        except SimError as exc:
            response.success, response.message = False, f"capture failed: {exc}"
            return response
        response.cloud = conv.arrays_to_cloud(cap.points, cap.colors, rd.CAMERA_FRAME, conv.time_msg(cap.stamp))
        response.camera_pose = conv.pose_stamped(cap.camera_pose, rd.BASE_FRAME, cap.stamp)
        response.joint_state = conv.joint_state_msg(cap.joint_names, cap.joint_positions, seconds=cap.stamp)
        response.success = True
        response.message = f"{len(cap.points)} points"
        return response

    def on_render_observer(self, request: RenderObserver.Request, response: RenderObserver.Response):
        p = self.p
        view = ((request.azimuth, request.elevation, request.distance) if request.distance > 0 else
                (float(p["observer_azimuth"]), float(p["observer_elevation"]), float(p["observer_distance"])))
        try:
            with self.lock:
                rgb = self.world.render_observer(int(request.width or p["observer_width"]),
                                                 int(request.height or p["observer_height"]), *view)
                now = self.world.time
        except SimError as exc:
            response.success, response.message = False, f"observer picture refused: {exc}"
            return response
        response.image = conv.rgb_image_msg(rgb, rd.BASE_FRAME, now)
        response.success, response.message = True, f"{rgb.shape[1]}x{rgb.shape[0]} observer picture"
        return response

    def on_gripper(self, request: Gripper.Request, response: Gripper.Response):
        timeout = float(request.timeout) if request.timeout > 0 else float(self.p["gripper_timeout"])
        try:
            if not np.isfinite(timeout) or not np.isfinite(request.effort):
                raise SimError("timeout and effort must be finite numbers")
            with self.lock:
                result = self.world.run_gripper(request.arm, float(request.target),
                                                request.effort if request.effort > 0 else None, timeout,
                                                step_hook=self.publish_state)
        except SimError as exc:
            response.success, response.message = False, f"gripper command rejected: {exc}"
            return response
        response.success = True
        response.measured_position, response.stalled = result.measured_position, result.stalled
        response.message = ("stalled before the target: something is between the fingers" if result.stalled
                            else "reached the target") + ("" if result.settled else " (still moving at timeout)")
        return response

    # -- trajectory action ---------------------------------------------------------------
    def on_execute(self, goal_handle):
        goal = goal_handle.request
        result = ExecuteTrajectory.Result()
        timeout = float(goal.timeout) if goal.timeout > 0 else float(self.p["trajectory_timeout"])
        try:
            names, times, positions, velocities = conv.trajectory_from_msg(goal.trajectory)
            if not np.isfinite(timeout):
                raise TrajectoryError(TrajectoryStatus.INVALID_GOAL, "timeout is not a finite number")
            with self.lock:
                follower = self.world.start_trajectory(names, times, positions, velocities, timeout,
                                                       goal.abort_on_collision)
        except TrajectoryError as exc:
            result.error_code, result.error_string = int(exc.status), str(exc)
            goal_handle.abort()
            self.get_logger().warn(f"trajectory rejected: {exc}")
            return result
        feedback = ExecuteTrajectory.Feedback()
        last_feedback = 0.0
        while rclpy.ok():
            with self.lock:
                if goal_handle.is_cancel_requested and follower.status == TrajectoryStatus.RUNNING:
                    self.world.cancel_trajectory()
                status, now = follower.status, self.world.time
                feedback.time_from_start = now - follower.start_time
                feedback.tracking_error = follower.tracking_error
                feedback.progress = follower.progress(now)
            if status != TrajectoryStatus.RUNNING:
                break
            if time.monotonic() - last_feedback > 0.05:
                goal_handle.publish_feedback(feedback)
                last_feedback = time.monotonic()
            time.sleep(0.005)
        result.error_code = int(follower.status) if follower.status != TrajectoryStatus.RUNNING else \
            int(TrajectoryStatus.PREEMPTED)
        result.error_string = follower.message
        result.final_tracking_error = follower.tracking_error
        result.duration = (follower.end_time or self.world.time) - follower.start_time
        if follower.status == TrajectoryStatus.SUCCESSFUL:
            goal_handle.succeed()
        elif goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        return result

    def shutdown(self) -> None:
        self._running = False
        self._stop.set()
        if self._physics.is_alive():
            self._physics.join(timeout=2.0)
        with self.lock:
            self.world.close()


def main(args=None) -> None:
    rclpy.init(args=args)
    node = node_or_exit(SimNode, "regrasp_sim")
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.shutdown()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
