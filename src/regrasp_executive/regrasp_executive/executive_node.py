"""regrasp_executive: runs Algorithm 1 when /regrasp/start_modeling is called.

The node owns the ROS side only: parameters, service/action clients with timeouts,
a watchdog on the other nodes, status/result publishing and the session recorder.
The loop itself is regrasp_executive.core.session.ModelingSession.
"""
from __future__ import annotations

import concurrent.futures
import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Optional

import numpy as np
import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters
from rosgraph_msgs.msg import Clock
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
from builtin_interfaces.msg import Duration
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from regrasp_interfaces.action import ExecuteTrajectory
from regrasp_interfaces.msg import ModelingResult, ModelingStatus
from regrasp_interfaces.srv import (AddView, Capture, CheckFinish, CommitGrasp, Gripper, PlanNextGrasp,
                                    PlanViews, RenderObserver, ResetModel, ResetSim, SaveModel, StartModeling)

from regrasp_executive import conversions as conv
from regrasp_sim.parameter_spec import from_values
from regrasp_sim.ros_parameters import NodeParameters, node_or_exit
from regrasp_sim.core.limits import check_object, robot_limits
from regrasp_sim.core.objects import ObjectError, load_object
from regrasp_executive.core import results
from regrasp_executive.core.liveness import PeerWatch
from regrasp_planner.core.budget import HARD_STOP, longest_search
from regrasp_executive.parameters import PARAMS, ExecutiveParams, relations
from regrasp_planner.core import finish
from regrasp_executive.core.session import (Cancelled, FinishCheck, GripperResult, ModelingSession, Motion,
                                            PortError, SessionConfig, SessionStats, ViewAdded, motion_duration)

PEERS = {"regrasp_sim": "sim", "regrasp_perception": "perception", "regrasp_planner": "planner"}
# Recorded with `ros2 bag record` (rosbag2, or the project's stand-in where ros2cli is
# absent): each topic with its publishers' offered QoS, so a replay latches what was latched.
RECORDED_TOPICS = [
    "/clock", "/robot_description", "/joint_states", "/regrasp/status",
    "/regrasp/perception/model", "/regrasp/perception/view_cloud", "/regrasp/perception/view_joint_state",
    "/regrasp/perception/events", "/regrasp/planner/observation_graph",
    # Evaluation only, when the sim publishes them: where the object really was in the hand
    # at every view (replay_benchmark scores the object frame's tracking with them).
    "/regrasp/sim/ground_truth/object_pose", "/regrasp/sim/ground_truth/joint_states",
]
# What rebuild_model needs from a bag (regrasp_perception's recording contract).
REBUILD_TOPICS = ["/robot_description", "/regrasp/perception/view_cloud", "/regrasp/perception/view_joint_state",
                  "/regrasp/perception/events"]

class RosPorts:
    """ModelingSession's ports over ROS: every call has a timeout and fails fast when a
    peer has died (the watchdog sets `fault`)."""

    def __init__(self, node: "ExecutiveNode"):
        self.n = node
        self.cancel_event: Optional[threading.Event] = None

    # -- plumbing ----------------------------------------------------------------------
    def _wait(self, future, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while not future.done():
            if self.n.fault:
                raise PortError(f"{what}: {self.n.fault}")
            if time.monotonic() > deadline:
                future.cancel()
                raise PortError(f"{what}: no answer within {timeout:.0f} s")
            time.sleep(0.01)
        if future.exception() is not None:
            raise PortError(f"{what}: {future.exception()}")
        return future.result()

    def _call(self, client, request, timeout: float, what: str):
        if not client.wait_for_service(timeout_sec=min(timeout, 5.0)):
            raise PortError(f"{what}: service {client.srv_name} not available")
        return self._wait(client.call_async(request), timeout, what)

    @property
    def quick(self) -> float:
        return float(self.n.p("service_timeout"))

    @property
    def slow(self) -> float:
        return float(self.n.p("planning_timeout"))

    # -- Ports -------------------------------------------------------------------------
    def reset_sim(self, obj, arm, seed):
        r = self._call(self.n.cli_reset_sim, ResetSim.Request(object=obj, holding_arm=arm, seed=int(seed)),
                       self.slow, "sim reset")
        if not r.success:
            raise PortError(f"sim reset: {r.message}")
        return conv.grasp_from_msg(r.grasp)

    def reset_model(self, arm):
        req = ResetModel.Request(holding_arm=arm, hand_in_object=conv.matrix_to_pose_msg(np.eye(4)))
        r = self._call(self.n.cli_reset_model, req, self.quick, "perception reset")
        if not r.success:
            raise PortError(f"perception reset: {r.message}")

    def joint_state(self):
        js = self._js_msg()
        return list(js.name), list(js.position)

    def plan_views(self, grasp):
        req = PlanViews.Request(grasp=conv.grasp_to_msg(grasp), joint_state=self._js_msg(),
                                model=self.n.latest_model or PointCloud2())
        r = self._call(self.n.cli_plan_views, req, self.slow, "view planning")
        if not r.success:
            raise PortError(f"view planning: {r.message}")
        return [conv.view_from_msg(v) for v in r.views]

    def move(self, joint_names, positions, allow_contact=False):
        names, current = self.joint_state()
        pos = dict(zip(names, current))
        missing = [j for j in joint_names if j not in pos]
        if missing:
            return Motion(False, f"joints {missing} not in /joint_states")
        duration = motion_duration(pos, joint_names, positions, self.n.p("max_joint_speed"),
                                   self.n.p("min_motion_time"))
        traj = JointTrajectory()
        traj.joint_names = list(joint_names)
        pt = JointTrajectoryPoint(positions=[float(p) for p in positions])
        pt.time_from_start = Duration(sec=int(duration), nanosec=int((duration % 1) * 1e9))
        traj.points = [pt]
        goal = ExecuteTrajectory.Goal(trajectory=traj, timeout=float(self.n.p("motion_timeout_margin")),
                                      abort_on_collision=not allow_contact)
        client = self.n.cli_trajectory
        if not client.wait_for_server(timeout_sec=5.0):
            raise PortError("trajectory action server not available")
        handle = self._wait(self.n.in_action_group(lambda: client.send_goal_async(goal)), self.quick,
                            "sending a trajectory")
        if not handle.accepted:
            return Motion(False, "trajectory rejected by the sim")
        # The sim runs at least at real time: duration + margin in wall time is generous.
        wall = duration + float(self.n.p("motion_timeout_margin")) + self.quick
        result_future = self.n.in_action_group(handle.get_result_async)
        deadline = time.monotonic() + wall
        while not result_future.done():
            if (self.cancel_event is not None and self.cancel_event.is_set()) or self.n.fault:
                # Stop the arm where it is rather than finishing the move.
                self.n.in_action_group(handle.cancel_goal_async)
                why = self.n.fault or "cancelled by request"
                if not self.n.fault:
                    raise Cancelled(why)
                raise PortError(f"trajectory execution: {why}")
            if time.monotonic() > deadline:
                self.n.in_action_group(handle.cancel_goal_async)
                raise PortError(f"trajectory execution: no result within {wall:.0f} s")
            time.sleep(0.01)
        res = result_future.result()
        result = res.result
        if res.status != GoalStatus.STATUS_SUCCEEDED or result.error_code != 0:
            return Motion(False, f"trajectory ended with code {result.error_code}: {result.error_string}",
                          collision=result.error_code == ExecuteTrajectory.Result.COLLISION)
        return Motion(True)

    def capture_and_add(self, object_may_have_moved=False):
        cap = self._call(self.n.cli_capture, Capture.Request(), self.quick, "capture")
        if not cap.success:
            raise PortError(f"capture: {cap.message}")
        req = AddView.Request(cloud=cap.cloud, camera_pose=cap.camera_pose, joint_state=cap.joint_state,
                              object_may_have_moved=bool(object_may_have_moved))
        r = self._call(self.n.cli_add_view, req, self.quick, "adding a view")
        if not r.accepted:
            self.n.get_logger().warning(f"perception rejected a view: {r.message}")
        return ViewAdded(int(r.points_in_model), bool(r.accepted), conv.hand_in_object_from_msg(r.hand_in_object))

    def check_finish(self, threshold):
        r = self._call(self.n.cli_check_finish, CheckFinish.Request(threshold=float(threshold)), self.quick,
                       "finish check")
        return FinishCheck(bool(r.finished), float(r.update_ratio), int(r.new_voxels), int(r.model_voxels))

    def plan_next_grasp(self, current, history, selector, seed):
        req = PlanNextGrasp.Request(model=self.n.latest_model or PointCloud2(),
                                    current=conv.grasp_to_msg(current),
                                    history=[conv.grasp_to_msg(g) for g in history],
                                    selector=selector, seed=int(seed), joint_state=self._js_msg())
        r = self._call(self.n.cli_plan_next, req, self.slow, "next-grasp planning")
        unseen = float(r.predicted_unseen_fraction)
        if not r.success:
            self.n.get_logger().warning(f"no next grasp: {r.message}")
            return [], r.message, unseen
        return [conv.handover_from_msg(h) for h in r.plans], "", unseen

    def gripper(self, arm, target):
        req = Gripper.Request(arm=arm, target=float(target), effort=float(self.n.p("gripper_effort")))
        r = self._call(self.n.cli_gripper, req, self.quick, f"{arm} gripper")
        return GripperResult(bool(r.success), float(r.measured_position), bool(r.stalled), r.message)

    def commit_grasp(self, new_arm):
        req = CommitGrasp.Request(handover_joint_state=self._js_msg(), new_arm=new_arm)
        r = self._call(self.n.cli_commit, req, self.quick, "committing the grasp")
        if not r.success:
            raise PortError(f"commit grasp: {r.message}")
        return int(r.points_in_model)

    def save_model(self, out_dir):
        out = Path(out_dir)
        req = SaveModel.Request(path=str(out / "model.ply"), with_mesh=True, mesh_path=str(out / "mesh.ply"))
        r = self._call(self.n.cli_save, req, self.slow, "saving the model")
        if not r.success:
            raise PortError(f"save model: {r.message}")
        return r.cloud_path, r.mesh_path, int(r.points)

    def render_observer(self):
        if not self.n.p("grasp_pictures"):
            raise PortError("grasp_pictures is off")
        r = self._call(self.n.cli_render_observer, RenderObserver.Request(), self.quick, "observer picture")
        if not r.success:
            raise PortError(f"observer picture: {r.message}")
        return conv.rgb_from_image_msg(r.image)

    def wrist_loads(self):
        """Each wrist's load (kg): the median over the readings that arrive in the next
        wrist_window seconds (fresh ones: the arms are still when the session asks)."""
        scale = self.n.wrist_scale()
        js = self._js_msg()
        readings = self.n.collect_wrenches(float(self.n.p("wrist_window")))
        out = {arm: scale.median_mass(arm, list(js.name), list(js.position), rs) for arm, rs in readings.items() if rs}
        if not out:
            raise PortError("no /wrist_ft readings")
        return out

    def _js_msg(self) -> JointState:
        js = self.n.latest_joint_state
        if js is None:
            raise PortError("no /joint_states received from the sim")
        return js


class ExecutiveNode(Node):
    def __init__(self):
        super().__init__("regrasp_executive")
        # Declared from ExecutiveParams (parameters.py); a bad value stops the node here with
        # a message naming it. Run-time changes apply from the next session on.
        self.params = NodeParameters(self, PARAMS, relations=relations)
        cb = ReentrantCallbackGroup()
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.cli_reset_sim = self.create_client(ResetSim, "/regrasp/sim/reset", callback_group=cb)
        self.cli_capture = self.create_client(Capture, "/regrasp/sim/capture", callback_group=cb)
        self.cli_gripper = self.create_client(Gripper, "/regrasp/sim/gripper", callback_group=cb)
        self.cli_render_observer = self.create_client(RenderObserver, "/regrasp/sim/render_observer",
                                                      callback_group=cb)
        # rclpy's ActionClient registers a request only after sending it: a response handled
        # meanwhile by another executor thread is dropped ("unexpected goal response").
        # Requests are therefore sent from a callback of the client's own mutually exclusive
        # group, so its responses cannot be processed until the request is registered.
        self.action_group = MutuallyExclusiveCallbackGroup()
        self.cli_trajectory = ActionClient(self, ExecuteTrajectory, "/regrasp/sim/execute_trajectory",
                                           callback_group=self.action_group)
        self._action_calls: queue.Queue = queue.Queue()
        self._action_gc = self.create_guard_condition(self._drain_action_calls, callback_group=self.action_group)
        self.cli_reset_model = self.create_client(ResetModel, "/regrasp/perception/reset", callback_group=cb)
        self.cli_add_view = self.create_client(AddView, "/regrasp/perception/add_view", callback_group=cb)
        self.cli_commit = self.create_client(CommitGrasp, "/regrasp/perception/commit_grasp", callback_group=cb)
        self.cli_check_finish = self.create_client(CheckFinish, "/regrasp/perception/check_finish",
                                                   callback_group=cb)
        self.cli_save = self.create_client(SaveModel, "/regrasp/perception/save_model", callback_group=cb)
        self.cli_plan_views = self.create_client(PlanViews, "/regrasp/planner/plan_views", callback_group=cb)
        self.cli_plan_next = self.create_client(PlanNextGrasp, "/regrasp/planner/plan_next_grasp",
                                                callback_group=cb)
        # The peers' parameter services: the planner's time_budget, and the watchdog's ping.
        self._param_clients = {peer: self.create_client(GetParameters, f"/{peer}/get_parameters", callback_group=cb)
                               for peer in PEERS}
        self.cli_planner_params = self._param_clients["regrasp_planner"]

        self.latest_joint_state: Optional[JointState] = None
        self.joint_state_wall = 0.0
        self.latest_model: Optional[PointCloud2] = None
        self.sim_time = 0.0
        self.true_mesh_path = ""
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, 10, callback_group=cb)
        self.create_subscription(PointCloud2, "/regrasp/perception/model", self._on_model, latched,
                                 callback_group=cb)
        self.create_subscription(Clock, "/clock", self._on_clock, 10, callback_group=cb)
        # The wrists' force/torque sensors: who carries the object at a handover's release.
        self._robot_description = ""
        self._wrist_scale = None
        self._wrench_lock = threading.Lock()
        self._wrench_since: Optional[float] = None
        self._wrenches: dict = {}
        self.create_subscription(String, "/robot_description", self._on_robot_description, latched,
                                 callback_group=cb)
        for arm in ("left", "right"):
            self.create_subscription(WrenchStamped, f"/wrist_ft/{arm}",
                                     lambda msg, arm=arm: self._on_wrench(arm, msg), 10, callback_group=cb)
        # Ground truth: evaluation only (after the session), never used by the loop.
        self.create_subscription(String, "/regrasp/sim/ground_truth/mesh_path", self._on_true_mesh, latched,
                                 callback_group=cb)

        self.pub_status = self.create_publisher(ModelingStatus, "/regrasp/status", 10)
        self.pub_result = self.create_publisher(ModelingResult, "/regrasp/result", latched)
        self.create_service(StartModeling, "/regrasp/start_modeling", self._on_start, callback_group=cb)
        self.create_service(Trigger, "/regrasp/cancel", self._on_cancel, callback_group=cb)
        self.create_timer(float(self.p("status_period")), self._publish_status, callback_group=cb)
        self.create_timer(float(self.p("watchdog_period")), self._watchdog, callback_group=cb)

        self._lock = threading.Lock()
        # What the robot can model, measured once on its model (regrasp_sim.core.limits):
        # requests are checked against it before anything moves.
        self._limits = concurrent.futures.ThreadPoolExecutor(max_workers=1).submit(robot_limits)
        self.session: Optional[ModelingSession] = None
        self.session_id = ""
        self.thread: Optional[threading.Thread] = None
        self._session_finished = threading.Event()
        self.fault = ""
        self.stats = SessionStats()
        self.coverage = -1.0
        self._peers = PeerWatch(PEERS, float(self.p("peer_missing_timeout")))
        self._pings: dict = {}              # peer -> (sent, future) of a ping not yet answered
        self._reported_slow = ""
        self._recorder: Optional[subprocess.Popen] = None
        self.get_logger().info("executive ready: call /regrasp/start_modeling")

    def p(self, name):
        return self.params[name]

    def in_action_group(self, fn, timeout: float = 10.0):
        """Run fn (an ActionClient request) in the action client's callback group."""
        box, done = {}, threading.Event()
        self._action_calls.put((fn, box, done))
        self._action_gc.trigger()
        if not done.wait(timeout):
            raise PortError("the executor did not run an action request in time")
        if "error" in box:
            raise PortError(f"action request failed: {box['error']}")
        return box["value"]

    def _drain_action_calls(self):
        while True:
            try:
                fn, box, done = self._action_calls.get_nowait()
            except queue.Empty:
                return
            try:
                box["value"] = fn()
            except Exception as e:  # handed to the waiting thread
                box["error"] = e
            done.set()

    # -- subscriptions -------------------------------------------------------------------
    def _on_joint_state(self, msg):
        self.latest_joint_state = msg
        self.joint_state_wall = time.monotonic()

    def _on_model(self, msg):
        self.latest_model = msg

    def _on_robot_description(self, msg):
        if msg.data and msg.data != self._robot_description:
            self._robot_description, self._wrist_scale = msg.data, None

    def wrist_scale(self):
        """The wrist load model on the robot of /robot_description (built at first use)."""
        from regrasp_common.core.robot_model import RobotModel
        from regrasp_common.core.wrist_load import WristLoadModel
        if self._wrist_scale is None:
            if not self._robot_description:
                raise PortError("no /robot_description: the wrists cannot be weighed")
            try:
                self._wrist_scale = WristLoadModel(RobotModel(self._robot_description))
            except Exception as e:   # a robot without wrist sensors in its description
                raise PortError(f"no wrist load model: {e}") from None
        return self._wrist_scale

    def _on_wrench(self, arm: str, msg) -> None:
        with self._wrench_lock:
            if self._wrench_since is None:
                return
        try:
            reading = conv.wrench_msg_to_arrays(msg)
        except ValueError:
            return
        with self._wrench_lock:
            if self._wrench_since is not None:
                self._wrenches.setdefault(arm, []).append(reading)

    def collect_wrenches(self, seconds: float) -> dict:
        """The wrist readings that arrive within the next `seconds` (wall time), per arm."""
        with self._wrench_lock:
            self._wrench_since, self._wrenches = time.monotonic(), {}
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not self.fault:
            time.sleep(0.01)
        with self._wrench_lock:
            out, self._wrench_since, self._wrenches = self._wrenches, None, {}
        return out

    def _on_clock(self, msg):
        self.sim_time = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _on_true_mesh(self, msg):
        self.true_mesh_path = msg.data

    # -- services -----------------------------------------------------------------------
    def busy(self) -> bool:
        # A session stops being busy when its result goes out, not when its thread ends:
        # whoever reacts to the result may start (or cancel) right away.
        return self.thread is not None and self.thread.is_alive() and not self._session_finished.is_set()

    def _on_start(self, req, resp):
        with self._lock:
            if self.busy():
                resp.accepted = False
                resp.message = (f"busy: session {self.session_id} is in {self.stats.state.name}; "
                                "call /regrasp/cancel first")
                return resp
            problem = self._validate(req)
            if problem:
                resp.accepted, resp.message = False, problem
                self.get_logger().error(f"start_modeling rejected: {problem}")
                return resp
            self.session_id = time.strftime("%Y%m%d-%H%M%S-") + uuid.uuid4().hex[:6]
            out = req.output_dir or str(Path(self.p("results_root")) / self.session_id)
            cfg = from_values(ExecutiveParams, self.params.values).session(
                object=req.object,
                selector=req.selector or self.p("default_selector"),
                update_ratio_threshold=req.update_ratio_threshold if req.update_ratio_threshold > 0
                else float(self.p("update_ratio_threshold")),
                seed=req.seed if req.seed >= 0 else int(self.p("default_seed")),
                initial_arm=req.initial_arm or self.p("default_arm"),
                output_dir=os.path.abspath(out))
            try:
                Path(cfg.output_dir).mkdir(parents=True, exist_ok=True)
                probe = Path(cfg.output_dir) / ".write_test"
                probe.write_text("")
                probe.unlink()
            except OSError as e:
                resp.accepted, resp.message = False, f"output_dir {cfg.output_dir} is not writable: {e}"
                return resp
            self.fault = ""
            self.coverage = -1.0
            self._peers.reset()
            self._pings.clear()
            ports = RosPorts(self)
            self.session = ModelingSession(cfg, ports, on_status=self._on_session_status,
                                           log=lambda m: self.get_logger().info(m))
            ports.cancel_event = self.session.cancel_event
            self.stats = self.session.stats
            self._session_finished = threading.Event()
            self.thread = threading.Thread(target=self._run_session,
                                           args=(self.session, cfg, self._session_finished), daemon=True)
            self.thread.start()
            resp.accepted = True
            resp.session_id = self.session_id
            resp.message = f"modeling '{cfg.object}' with selector '{cfg.selector}' into {cfg.output_dir}"
            self.get_logger().info(resp.message)
            return resp

    def _validate(self, req) -> str:
        if not req.object.strip():
            return "object is empty: give a built-in name (e.g. 'mug') or a mesh path"
        looks_like_path = "/" in req.object or req.object.lower().endswith((".stl", ".obj", ".ply"))
        if looks_like_path and not os.path.isfile(req.object):
            return f"mesh file '{req.object}' does not exist"
        if looks_like_path and not os.access(req.object, os.R_OK):
            return f"mesh file '{req.object}' is not readable"
        if req.initial_arm and req.initial_arm not in ("left", "right"):
            return f"initial_arm must be 'left' or 'right', not '{req.initial_arm}'"
        try:   # a mesh the robot cannot model is refused here, with the measured reason
            check_object(load_object(req.object, check=False), self._limits.result(timeout=120.0))
        except ObjectError as e:
            return str(e)
        if not 0.0 <= req.update_ratio_threshold < 1.0:
            return f"update_ratio_threshold {req.update_ratio_threshold} is outside [0, 1)"
        try:
            finish.rule_for(req.selector or self.p("default_selector"), str(self.p("finish_rule")))
        except ValueError as e:
            return f"parameter finish_rule: {e}"
        # Right after a graph starts, discovery may lag by a second or two.
        deadline = time.monotonic() + float(self.p("peer_wait"))
        peers = self._missing_peers()
        while peers and time.monotonic() < deadline:
            time.sleep(0.2)
            peers = self._missing_peers()
        if peers:
            return f"nodes not running: {', '.join(peers)}"
        return self._check_planning_timeout()

    def _check_planning_timeout(self) -> str:
        """The planner's longest search (its time_budget x HARD_STOP) must end before the
        executive stops waiting for it, or a plan found late is thrown away."""
        req = GetParameters.Request(names=["time_budget"])
        if not self.cli_planner_params.wait_for_service(timeout_sec=2.0):
            self.get_logger().warning("cannot read the planner's time_budget: its parameter service is missing")
            return ""
        future = self.cli_planner_params.call_async(req)
        deadline = time.monotonic() + 5.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        values = future.result().values if future.done() and future.result() is not None else []
        if not values or values[0].type != ParameterType.PARAMETER_DOUBLE:
            self.get_logger().warning("cannot read the planner's time_budget; planning_timeout not checked")
            return ""
        longest, timeout = longest_search(values[0].double_value), float(self.p("planning_timeout"))
        if longest >= timeout:
            return (f"the planner may search up to {longest:g} s (time_budget {values[0].double_value:g} s x "
                    f"{HARD_STOP}) but planning_timeout is {timeout:g} s: raise the executive's planning_timeout "
                    f"or lower the planner's time_budget")
        return ""

    def _on_cancel(self, req, resp):
        if not self.busy():
            resp.success, resp.message = False, "no session is running"
            return resp
        self.session.cancel()
        self.get_logger().warning(f"cancel requested for session {self.session_id}")
        resp.success, resp.message = True, f"session {self.session_id} is stopping; partial model is saved"
        return resp

    # -- session -------------------------------------------------------------------------
    def _run_session(self, session: ModelingSession, cfg: SessionConfig, finished: threading.Event):
        session_id = self.session_id
        sim_start = self.sim_time
        wall_start = time.monotonic()
        self._start_recorder(cfg.output_dir)
        stats = session.run()
        summary = {
            "session_id": session_id, "status": stats.state.name, "object": cfg.object,
            "selector": cfg.selector, "seed": cfg.seed, "update_ratio_threshold": cfg.update_ratio_threshold,
            "regrasps": stats.regrasps, "grasp_failures": stats.grasp_failures,
            "views_captured": stats.views_captured, "failed_views": stats.failed_views,
            "points": int(session.saved.get("points", stats.points_in_model)),
            "update_ratio_final": stats.last_update_ratio, "end_reason": stats.end_reason,
            "finish_rule": finish.rule_for(cfg.selector, cfg.finish_rule),
            "predicted_unseen_fraction": stats.predicted_unseen_fraction, "coverage": None, "chamfer_l1_mm": None,
            "f_score_5mm": None, "sim_time_s": round(self.sim_time - sim_start, 3),
            "wall_time_s": round(time.monotonic() - wall_start, 3), "detail": stats.detail,
            "output_dir": cfg.output_dir, "model_ply": session.saved.get("model"),
            "mesh_ply": session.saved.get("mesh"), "grasp_sequence": stats.grasp_sequence,
            "transitions": stats.transitions, **results.session_trace(stats),
            "parameters_changed": {p.name: self.p(p.name) for p in PARAMS if self.p(p.name) != p.default},
        }
        if "error" in session.saved:
            summary["save_error"] = session.saved["error"]
        truth = session.initial_grasp_truth
        if truth is not None and self.true_mesh_path and session.saved.get("model"):
            try:
                ev = results.evaluate_model(session.saved["model"], self.true_mesh_path, truth.pose)
                summary.update(ev)
                summary["true_mesh"] = results.keep_true_mesh(self.true_mesh_path, cfg.output_dir)
                # The sim's first grasp (hand in the mesh frame): the model's frame against the truth offline.
                summary["true_hand_in_mesh"] = np.asarray(truth.pose, float).round(9).tolist()
                self.coverage = ev["coverage"]
            except Exception as e:
                summary["evaluation_error"] = f"{type(e).__name__}: {e}"
                self.get_logger().error(f"evaluation failed: {e}")
        summary["bag"] = str(Path(cfg.output_dir) / "bag") if self.p("record_bag") else None
        results.write_summary(cfg.output_dir, summary)
        self._publish_status()
        # The bag is closed before the result goes out: whoever reacts to the result
        # finds every output complete (the bag holds the final status, not the result).
        self._stop_recorder()
        if self.p("write_report"):
            self._write_report(cfg.output_dir)
        finished.set()
        self.pub_result.publish(conv.result_to_msg(summary, session_id, self.get_clock().now().to_msg()))
        self.get_logger().info(
            f"session {session_id} {summary['status']}: {summary['regrasps']} re-grasps, "
            f"{summary['views_captured']} views, {summary['points']} points, coverage {summary['coverage']}, "
            f"summary in {cfg.output_dir}/summary.json")

    def _write_report(self, out_dir: str) -> None:
        """report.html beside the outputs; a failure is logged, the session's outputs stay."""
        from regrasp_executive.core import report
        try:
            path = report.build_session_report(out_dir)
            self.get_logger().info(f"session report: {path}")
        except Exception as e:   # a report is never worth a session
            self.get_logger().error(f"the session report failed: {type(e).__name__}: {e}")

    def _on_session_status(self, stats: SessionStats):
        self._publish_status()

    def _publish_status(self):
        try:
            msg = conv.status_to_msg(self.stats, self.session_id, self.coverage, self.get_clock().now().to_msg())
            self.pub_status.publish(msg)
        except Exception as e:  # never let status kill a callback thread
            self.get_logger().warning(f"status publish failed: {e}")

    # -- liveness --------------------------------------------------------------------------
    def _missing_peers(self) -> list[str]:
        names = set(self.get_node_names())
        return [n for n in PEERS if n not in names]

    def _watchdog(self):
        if not self.busy() or self.fault:
            return
        now = time.monotonic()
        w = self._peers
        w.missing_timeout, w.ping_timeout = float(self.p("peer_missing_timeout")), float(self.p("ping_timeout"))
        w.topics["/joint_states"] = ("regrasp_sim", float(self.p("joint_states_timeout")))
        for peer in [p for p, (_, future) in self._pings.items() if future.done()]:
            del self._pings[peer]           # answered: alive
        verdict = w.check(now, self.get_node_names(),
                          {"/joint_states": self.joint_state_wall} if self.joint_state_wall else {},
                          {peer: sent for peer, (sent, _) in self._pings.items()})
        if verdict.dead:
            self.fault = f"node(s) gone: {', '.join(verdict.dead)}"
            self.get_logger().error(f"{self.fault}; aborting session {self.session_id}")
            return
        for peer in verdict.ping:
            ping = GetParameters.Request(names=["use_sim_time"])
            self._pings[peer] = (now, self._param_clients[peer].call_async(ping))
        slow = ", ".join(verdict.slow)
        if slow and slow.split(" (")[0] != self._reported_slow.split(" (")[0]:
            self.get_logger().warning(f"slow, still in the graph and answering: {slow}; waiting (calls keep "
                                      f"their timeouts)")
        self._reported_slow = slow

    # -- recording -------------------------------------------------------------------------
    def _start_recorder(self, out_dir: str):
        if not self.p("record_bag"):
            return
        bag = Path(out_dir) / "bag"
        if bag.exists():
            shutil.rmtree(bag)
        ros2 = shutil.which("ros2")
        if ros2 is None:
            self.get_logger().error("no `ros2` command on PATH (run 'make setup' and source scripts/env.sh): "
                                    "this session is not recorded")
            return
        cmd = [ros2, "bag", "record", "-s", "mcap", "-o", str(bag), *RECORDED_TOPICS]
        # Its own session (a Ctrl-C of the graph must not cut the bag before the last status),
        # yet it must not outlive this node: a SIGKILLed executive takes it along (SIGINT
        # closes the bag; util-linux's setpriv, on every Debian and Ubuntu).
        setpriv = shutil.which("setpriv")
        if setpriv:
            cmd = [setpriv, "--pdeathsig", "INT", "--", *cmd]
        before = {t: self.count_subscribers(t) for t in REBUILD_TOPICS}
        log = open(Path(out_dir) / "recorder.log", "w")
        self._recorder = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.get_logger().info(f"recording to {bag} (pid {self._recorder.pid})")
        # The loop may start only once the recorder listens to what a rebuild needs:
        # the perception reset event is published once, right at the start.
        deadline = time.monotonic() + 20.0
        while any(self.count_subscribers(t) <= n for t, n in before.items()):
            if time.monotonic() > deadline or self._recorder.poll() is not None:
                self.get_logger().warning("the recorder did not subscribe to every topic in time; "
                                          f"the bag may be incomplete (see {out_dir}/recorder.log)")
                break
            time.sleep(0.1)
        time.sleep(0.3)  # publisher-side matching follows discovery

    def _stop_recorder(self):
        proc, self._recorder = self._recorder, None
        if proc is None:
            return
        time.sleep(0.5)  # the last status/model messages
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(20)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def shutdown(self):
        if self.busy():
            self.session.cancel()
            self.thread.join(30)
        self._stop_recorder()


def main(args=None):
    rclpy.init(args=args)
    node = node_or_exit(ExecutiveNode, "regrasp_executive")
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
