"""regrasp_perception node: serves the model-building services of CONVENTIONS.md.

Thin on purpose: declares parameters, converts messages (conversions.py) and calls the
ROS-free ModelBuilder. Every request that changes the model is also published on the
recording topics of recording.py, so a bag of a session can be rebuilt offline.
"""
from __future__ import annotations

import threading

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from regrasp_common.core.robot import CAMERA_FRAME, HAND_FRAME
from regrasp_interfaces.srv import AddView, CheckFinish, CommitGrasp, ResetModel, SaveModel

from regrasp_sim.ros_parameters import NodeParameters, node_or_exit

from . import conversions as conv
from . import recording
from .core.meshing import SaveError
from .core.model_builder import FrameError, ModelBuilder, PerceptionConfig
from .parameters import PARAMS, relations

OBJECT_FRAME = "object"
BASE_FRAME = "base_link"

class PerceptionNode(Node):
    def __init__(self):
        super().__init__("regrasp_perception")
        # Declared from parameters.py; a bad value stops the node here with a message naming it.
        self.params = NodeParameters(self, PARAMS, relations=relations)
        core = PerceptionConfig().to_flat()
        self.config = PerceptionConfig.from_flat({n: v for n, v in self.params.values.items() if n in core})
        self.builder: ModelBuilder | None = None
        self._lock = threading.Lock()
        self._seq = 0
        self._views = 0
        # Stamp of the last view's cloud (the sim's clock): the model, markers and object
        # frame carry it, so TF lookups happen in the clouds' clock; zero (= latest) before.
        self._stamp = Time()
        self._cameras_done: list[np.ndarray] = []   # accepted views' camera positions, object frame

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        self.create_subscription(String, "/robot_description", self._on_robot_description, latched)
        self.model_pub = self.create_publisher(PointCloud2, "/regrasp/perception/model", latched)
        self.marker_pub = self.create_publisher(MarkerArray, "/regrasp/perception/markers", latched)
        self.view_cloud_pub = self.create_publisher(PointCloud2, recording.VIEW_CLOUD_TOPIC, reliable)
        self.view_js_pub = self.create_publisher(JointState, recording.VIEW_JOINT_STATE_TOPIC, reliable)
        self.events_pub = self.create_publisher(String, recording.EVENTS_TOPIC, reliable)
        # The object frame (child of the holding hand, registration corrections included):
        # regrasp_viewer's state publisher puts it on /tf; the live viewer reads it too.
        self.object_frame_pub = self.create_publisher(TransformStamped, "/regrasp/perception/object_frame",
                                                      latched)
        self.create_service(AddView, "/regrasp/perception/add_view", self._add_view)
        self.create_service(CommitGrasp, "/regrasp/perception/commit_grasp", self._commit_grasp)
        self.create_service(CheckFinish, "/regrasp/perception/check_finish", self._check_finish)
        self.create_service(ResetModel, "/regrasp/perception/reset", self._reset)
        self.create_service(SaveModel, "/regrasp/perception/save_model", self._save_model)
        self._urdf: str | None = None
        self._follower: recording.Follower | None = None
        if self.params["follow_recording"]:
            self._follower = recording.Follower(self._recorded_builder)
            self.create_subscription(String, recording.EVENTS_TOPIC, self._on_recorded_event, reliable)
            self.create_subscription(PointCloud2, recording.VIEW_CLOUD_TOPIC, self._on_recorded_cloud, reliable)
            self.create_subscription(JointState, recording.VIEW_JOINT_STATE_TOPIC, self._on_recorded_joints, reliable)
            self.get_logger().info("following a recorded session on the recording topics (ros2 bag play)")
        self.get_logger().info(f"waiting for /robot_description (registration: {self.config.registration.method}, "
                               f"voxel {self.config.voxel_size * 1000:.1f} mm)")

    # -- robot ----------------------------------------------------------------------
    def _on_robot_description(self, msg: String) -> None:
        try:
            builder = ModelBuilder(msg.data, self.config)
        except Exception as exc:  # a bad URDF must not kill the node
            self.get_logger().error(f"cannot build the robot model from /robot_description: {exc}")
            return
        with self._lock:
            self.builder = builder
            self._urdf = msg.data
        self._follow()
        self.get_logger().info(f"robot model ready ({len(builder.body.links)} links with collision geometry)")
        if builder.body.skipped:
            self.get_logger().warning(f"{len(builder.body.skipped)} robot meshes not found, so the self filter "
                                      f"keeps their points: {'; '.join(builder.body.skipped[:3])}")

    # -- following a recorded session ---------------------------------------------
    def _recorded_builder(self, config_flat: dict) -> ModelBuilder:
        from .tools.rebuild_model import builder_factory
        return builder_factory(self._urdf)(config_flat)

    def _on_recorded_event(self, msg: String) -> None:
        try:
            ev = recording.loads(msg.data)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring a recorded event that is not one: {exc}")
            return
        with self._lock:
            self._follower.queue_event(ev)
        self._follow()

    def _on_recorded_cloud(self, msg: PointCloud2) -> None:
        try:
            pts, cols = conv.cloud_to_arrays(msg)
        except conv.ConversionError:
            pts, cols = np.empty((0, 3)), None   # rejected as online
        with self._lock:
            self._follower.views.append(recording.RecordedView(conv.stamp_to_ns(msg.header.stamp),
                                                               msg.header.frame_id, pts, cols))
        self._follow()

    def _on_recorded_joints(self, msg: JointState) -> None:
        names, pos = conv.joint_state_arrays(msg)
        with self._lock:
            self._follower.joint_states.append(recording.RecordedJointState(conv.stamp_to_ns(msg.header.stamp),
                                                                            names, pos))
        self._follow()

    def _follow(self) -> None:
        """Apply what the recording received so far allows (once the robot is known)."""
        if self._follower is None:
            return
        with self._lock:
            if self._urdf is None:
                return
            try:
                applied = self._follower.advance()
            except Exception as exc:  # a bad recording must not kill the node
                self.get_logger().error(f"cannot follow the recording: {exc}")
                self._follower.drop_pending()
                return
            if self._follower.builder is not None:
                self.builder = self._follower.builder
            if applied:
                r = self._follower.report
                self._publish_model()
                self.get_logger().info(f"recording followed: {r.resets} reset(s), {r.views} view(s) "
                                       f"({r.accepted} accepted), {r.commits} handover(s); "
                                       f"{len(self.builder.model) if self.builder else 0} voxels in the model")

    def _no_robot(self) -> str:
        return "no robot model yet: /robot_description (transient local) has not been received"

    # -- services -------------------------------------------------------------------
    def _reset(self, req: ResetModel.Request, resp: ResetModel.Response):
        with self._lock:
            if self.builder is None:
                resp.success, resp.message = False, self._no_robot()
                return self._log(resp, False)
            try:
                H = conv.pose_msg_to_matrix(req.hand_in_object)
                resp.message = self.builder.reset(req.holding_arm, H)
                resp.success = True
            except (conv.ConversionError, FrameError) as exc:
                resp.success, resp.message = False, f"reset refused: {exc}"
                return self._log(resp, False)
            self._views = 0
            self._cameras_done, self._stamp = [], Time()
            self._publish_event(recording.reset_event(self._next_seq(), self.builder.holding_arm, H,
                                                      self.config.to_flat()))
            self._publish_model()
        return self._log(resp, True)

    def _add_view(self, req: AddView.Request, resp: AddView.Response):
        with self._lock:
            if self.builder is None:
                resp.accepted, resp.message = False, self._no_robot()
                return self._log(resp, False)
            try:
                pts, cols = conv.cloud_to_arrays(req.cloud)
                names, pos = conv.joint_state_arrays(req.joint_state)
            except conv.ConversionError as exc:
                resp.accepted, resp.message = False, f"view rejected: {exc}"
                resp.points_in_grasp, resp.points_in_model = len(self.builder.P_i), len(self.builder.model)
                return self._log(resp, False)
            cam = self._camera_pose(req)
            if req.object_may_have_moved:
                self.builder.suspect_object_moved()
            r = self.builder.add_view(pts, cols, req.cloud.header.frame_id, names, pos, cam)
            if self.builder.is_set:
                resp.hand_in_object = conv.matrix_to_pose_msg(self.builder.hand_in_object())
            else:
                resp.hand_in_object.orientation.w = 0.0     # no grasp set: no pose (all zeros)
            resp.accepted, resp.message = r.accepted, r.message
            resp.points_in_view, resp.points_in_grasp, resp.points_in_model = (
                r.points_in_view, r.points_in_grasp, r.points_in_model)
            resp.registration, resp.fitness, resp.rmse = r.registration, float(r.fitness), float(r.rmse)
            self._record_view(req, cam, r.accepted, r.points_in_model)
            if r.accepted:
                self._stamp = req.cloud.header.stamp
                self._camera_done(names, pos)
                self._publish_model()
            self._views += 1
        if r.accepted:
            t = r.timings
            resp.message += f" [{t.get('total', 0) * 1000:.0f} ms]"
        return self._log(resp, r.accepted)

    def _commit_grasp(self, req: CommitGrasp.Request, resp: CommitGrasp.Response):
        with self._lock:
            if self.builder is None:
                resp.success, resp.message = False, self._no_robot()
                return self._log(resp, False)
            try:
                names, pos = conv.joint_state_arrays(req.handover_joint_state)
                resp.message = self.builder.commit_grasp(names, pos, req.new_arm)
                resp.success = True
            except (conv.ConversionError, FrameError) as exc:
                resp.success, resp.message = False, f"commit refused: {exc}"
            resp.points_in_model = len(self.builder.model)
            if resp.success:
                self._publish_event(recording.commit_event(self._next_seq(), names, pos, req.new_arm, True))
                self._publish_model()
        return self._log(resp, resp.success)

    def _check_finish(self, req: CheckFinish.Request, resp: CheckFinish.Response):
        with self._lock:
            if self.builder is None or not self.builder.is_set:
                resp.finished, resp.update_ratio = False, -1.0
                resp.message = self._no_robot() if self.builder is None else "the model is not reset"
                return self._log(resp, False)
            try:
                f = self.builder.check_finish(float(req.threshold))
            except ValueError as exc:
                resp.finished, resp.update_ratio, resp.message = False, -1.0, str(exc)
                return self._log(resp, False)
            resp.finished, resp.update_ratio = f.finished, float(f.update_ratio)
            resp.new_voxels, resp.model_voxels, resp.message = f.new_voxels, f.model_voxels, f.message
        return self._log(resp, True)

    def _save_model(self, req: SaveModel.Request, resp: SaveModel.Response):
        with self._lock:
            if self.builder is None:
                resp.success, resp.message = False, self._no_robot()
                return self._log(resp, False)
            try:
                cloud, mesh, n = self.builder.save(req.path, req.with_mesh, req.mesh_path)
            except (SaveError, OSError, ValueError) as exc:
                resp.success, resp.message = False, f"save failed: {exc}"
                return self._log(resp, False)
            resp.success, resp.cloud_path, resp.mesh_path, resp.points = True, cloud, mesh, n
            resp.message = f"saved {n} points to {cloud}" + (f" and a mesh to {mesh}" if mesh else "")
        return self._log(resp, True)

    # -- helpers --------------------------------------------------------------------
    def _camera_pose(self, req) -> np.ndarray | None:
        """The request's camera pose for the cross-check, when it is a real base-frame pose."""
        if req.camera_pose.header.frame_id not in (BASE_FRAME,):
            return None
        try:
            return conv.pose_msg_to_matrix(req.camera_pose.pose)
        except conv.ConversionError:
            return None

    def _camera_done(self, names, positions) -> None:
        try:
            q = self.builder.frame.configuration(names, positions)
            self._cameras_done.append(self.builder.frame.frame_in_object(q, CAMERA_FRAME)[:3, 3])
        except FrameError:  # a robot without the camera frame: no done-view marker
            pass

    def _next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def _recording_on(self) -> bool:
        # A follower republishing what it follows would feed itself.
        return self.params["publish_recording"] and self._follower is None

    def _publish_event(self, event: dict) -> None:
        if self._recording_on():
            self.events_pub.publish(String(data=recording.dumps(event)))

    def _record_view(self, req, cam, accepted: bool, points_in_model: int) -> None:
        if not self._recording_on():
            return
        stamp = req.cloud.header.stamp
        self.view_cloud_pub.publish(req.cloud)
        js = JointState()
        js.header.stamp, js.header.frame_id = stamp, req.joint_state.header.frame_id
        js.name, js.position = list(req.joint_state.name), list(req.joint_state.position)
        js.velocity, js.effort = list(req.joint_state.velocity), list(req.joint_state.effort)
        self.view_js_pub.publish(js)
        self._publish_event(recording.add_view_event(self._next_seq(), self._views, conv.stamp_to_ns(stamp),
                                                     req.cloud.header.frame_id, cam, accepted, points_in_model,
                                                     req.object_may_have_moved))

    def _publish_model(self) -> None:
        b = self.builder
        if b is None:
            return
        stamp = self._stamp
        if b.is_set:
            self.object_frame_pub.publish(conv.object_frame_msg(HAND_FRAME[b.holding_arm], OBJECT_FRAME,
                                                                b.hand_in_object(), stamp))
        if not self.params["publish_model"]:
            return
        p, c, _ = b.model_arrays()
        self.model_pub.publish(conv.arrays_to_cloud(p, c, OBJECT_FRAME, stamp))
        text = (f"grasp {b.grasp_index} ({b.holding_arm or '-'}): {len(b.P_i)} voxels in P_i, "
                f"{len(b.model)} in model")
        self.marker_pub.publish(conv.model_markers(OBJECT_FRAME, stamp, b.crop_center, b.config.crop_radius,
                                                   b.hand_in_object() if b.is_set else None, text,
                                                   np.array(self._cameras_done).reshape(-1, 3)))

    def _log(self, resp, ok: bool):
        # rclpy forbids two severities at one call site: one line per severity.
        if ok:
            self.get_logger().info(resp.message)
        else:
            self.get_logger().warning(resp.message)
        return resp


def main(args=None):
    rclpy.init(args=args)
    node = node_or_exit(PerceptionNode, "regrasp_perception")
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
