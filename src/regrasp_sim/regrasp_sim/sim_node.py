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
from rcl_interfaces.msg import ParameterDescriptor  # noqa: E402
from rclpy.action import ActionServer, CancelResponse, GoalResponse  # noqa: E402
from rclpy.callback_groups import ReentrantCallbackGroup  # noqa: E402
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image, JointState  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402

from regrasp_interfaces.action import ExecuteTrajectory  # noqa: E402
from regrasp_interfaces.srv import Capture, Gripper, RenderObserver, ResetSim  # noqa: E402
from regrasp_sim import conversions as conv  # noqa: E402
from regrasp_sim.core import robot_description as rd  # noqa: E402
from regrasp_sim.core.model_builder import PhysicsConfig  # noqa: E402
from regrasp_sim.core.objects import ObjectError  # noqa: E402
from regrasp_sim.core.sensors import SensorConfig  # noqa: E402
from regrasp_sim.core.trajectory import TrajectoryError, TrajectoryStatus  # noqa: E402
from regrasp_sim.core.world import OBSERVER_VIEW, SimError, TalosWorld  # noqa: E402

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

PARAMETERS = {
    # name: (default, description)
    "timestep": (0.002, "physics timestep (s); contact solref follows as 2 x timestep (measured to hold objects)"),
    "idle_real_time_factor": (1.0, "sim/wall speed when nothing is commanded (saves CPU); <= 0 = unlimited"),
    "busy_real_time_factor": (0.0, "sim/wall speed while a trajectory runs; <= 0 = as fast as possible"),
    "joint_state_rate": (50.0, "/joint_states publishing rate (Hz of sim time)"),
    "clock_rate": (100.0, "/clock publishing rate (Hz of sim time)"),
    "ground_truth_rate": (10.0, "ground-truth object pose rate (Hz of sim time)"),
    "max_publish_rate_wall": (100.0, "cap on each of those rates in wall-clock Hz (the sim may run 20x faster)"),
    "image_rate": (1.0, "color/depth/camera_info publishing rate (Hz wall); 0 = off (captures still work)"),
    "image_width": (320, "published image width (px)"),
    "image_height": (240, "published image height (px)"),
    "capture_width": (320, "capture service image width (px)"),
    "capture_height": (240, "capture service image height (px)"),
    "max_range": (1.5, "default capture range (m): farther points are dropped"),
    "sensor_seed": (0, "seed of the per-joint encoder bias (the robot's calibration error)"),
    "joint_noise_std": (2e-4, "encoder white noise (rad)"),
    "joint_bias_std": (1.5e-3, "per-joint encoder bias std (rad)"),
    "depth_noise": (True, "depth corruption on (the four depth_* / grazing settings below)"),
    "depth_sigma_base": (0.0012, "depth noise std at 0.4 m (m)"),
    "depth_sigma_quad": (0.0019, "depth noise growth: + this * (z - 0.4)^2 (m)"),
    "depth_quantization": (0.0015, "disparity quantization step at 1 m, grows with z^2 (m); 0 = off"),
    "grazing_angle_deg": (78.0, "pixels seen more obliquely than this are dropped (deg)"),
    "depth_dropout": (0.002, "fraction of randomly missing depth pixels"),
    "rgb_noise_std": (3.0, "color noise std (0..255)"),
    "gripper_effort": (1.0, "default gripper effort limit (N*m; the URDF limit)"),
    "grasp_failure_rate": (0.0, "fraction of handover closings whose fingers slide off the object (paper Fig. 7 "
                                "failure injection; 0 = off)"),
    "grasp_failure_seed": (0, "seed of the grasp-failure draws"),
    "gripper_timeout": (2.0, "default gripper settle time limit (s sim)"),
    "trajectory_timeout": (1.0, "default time allowed after a trajectory's end to reach the goal (s sim)"),
    "initial_object": ("", "object loaded at start-up (built-in name or mesh path); empty = none"),
    "initial_arm": ("left", "arm holding initial_object"),
    "initial_seed": (0, "grasp seed for initial_object"),
    "ground_truth_dir": ("/tmp/regrasp_sim_ground_truth", "where the true mesh of the loaded object is written"),
    "observer_width": (640, "render_observer picture width when the request gives 0 (px)"),
    "observer_height": (480, "render_observer picture height when the request gives 0 (px)"),
    "observer_azimuth": (OBSERVER_VIEW[0], "default observer camera azimuth (deg, base_link; 180 = in front of the "
                                           "robot looking back at it)"),
    "observer_elevation": (OBSERVER_VIEW[1], "default observer camera elevation (deg; < 0 = from above)"),
    "observer_distance": (OBSERVER_VIEW[2], "default observer camera distance from its aim point (m)"),
}


class SimNode(Node):
    def __init__(self):
        super().__init__("regrasp_sim")
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.p = p
        ts = float(p["timestep"])
        # Measured pairs: 2 ms with solref 0.004, 1 ms with 0.002 (DESIGN.md §3).
        physics = PhysicsConfig(timestep=ts, contact_solref=(2.0 * ts, 1.0), gripper_effort=float(p["gripper_effort"]))
        sensors = SensorConfig(seed=int(p["sensor_seed"]), joint_noise_std=float(p["joint_noise_std"]),
                               joint_bias_std=float(p["joint_bias_std"]), depth_noise=bool(p["depth_noise"]),
                               depth_sigma_base=float(p["depth_sigma_base"]),
                               depth_sigma_quad=float(p["depth_sigma_quad"]),
                               depth_quantization=float(p["depth_quantization"]),
                               grazing_angle_deg=float(p["grazing_angle_deg"]),
                               depth_dropout=float(p["depth_dropout"]),
                               rgb_noise_std=float(p["rgb_noise_std"]), width=int(p["capture_width"]),
                               height=int(p["capture_height"]), max_range=float(p["max_range"]))
        self.lock = threading.RLock()
        self.world = TalosWorld(rd.talos_urdf(), physics, sensors)
        self.world.set_grasp_failure(float(p["grasp_failure_rate"]), int(p["grasp_failure_seed"]))
        self.gt_dir = Path(p["ground_truth_dir"])
        self.reset_count = 0

        group = ReentrantCallbackGroup()
        self.pub_description = self.create_publisher(String, "/robot_description", LATCHED)
        self.pub_joints = self.create_publisher(JointState, "/joint_states", 10)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_color = self.create_publisher(Image, "/regrasp/sim/camera/color/image_raw", 2)
        self.pub_depth = self.create_publisher(Image, "/regrasp/sim/camera/depth/image_raw", 2)
        self.pub_info = self.create_publisher(CameraInfo, "/regrasp/sim/camera/camera_info", 2)
        self.pub_gt_pose = self.create_publisher(PoseStamped, "/regrasp/sim/ground_truth/object_pose", 10)
        # The true joint positions (no encoder noise): with the object pose, where the object
        # really is in each hand -- what a recorded session is checked against offline.
        self.pub_gt_joints = self.create_publisher(JointState, "/regrasp/sim/ground_truth/joint_states", 10)
        self.pub_gt_mesh = self.create_publisher(String, "/regrasp/sim/ground_truth/mesh_path", LATCHED)
        self.pub_description.publish(String(data=self.world.urdf))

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
        if p["initial_object"]:
            try:
                with self.lock:
                    self._reset(p["initial_object"], p["initial_arm"], None, int(p["initial_seed"]))
            except (SimError, ObjectError) as exc:
                self.get_logger().error(f"initial object not loaded: {exc}")

        self._running = True
        self._physics = threading.Thread(target=self.physics_loop, name="physics", daemon=True)
        self._physics.start()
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
            rtf = float(self.p["busy_real_time_factor"] if busy else self.p["idle_real_time_factor"])
            if busy != was_busy or now < sim0:
                wall0, sim0, was_busy = time.monotonic(), now, busy
            if rtf > 0:
                ahead = (now - sim0) / rtf - (time.monotonic() - wall0)
                if ahead > 0:
                    time.sleep(min(ahead, 0.05))
            else:
                time.sleep(0)   # let callbacks take the lock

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
            self.pub_clock.publish(Clock(clock=conv.time_msg(now)))
        if self._due("joints", now, float(self.p["joint_state_rate"]), force):
            names, q, v, e = self.world.measured_joint_state()
            self.pub_joints.publish(conv.joint_state_msg(names, q, v, e, now))
        if self.world.obj is not None and self._due("gt", now, float(self.p["ground_truth_rate"]), force):
            self.pub_gt_pose.publish(conv.pose_stamped(self.world.object_pose(), rd.BASE_FRAME, now))
            names, _, v, e = self.world.measured_joint_state()
            self.pub_gt_joints.publish(conv.joint_state_msg(names, self.world.true_positions(), v, e, now))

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
        response.cloud = conv.cloud_to_msg(cap.points, cap.colors, rd.CAMERA_FRAME, cap.stamp)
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
        if self._physics.is_alive():
            self._physics.join(timeout=2.0)
        with self.lock:
            self.world.close()


def main(args=None) -> None:
    rclpy.init(args=args)
    node = SimNode()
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
