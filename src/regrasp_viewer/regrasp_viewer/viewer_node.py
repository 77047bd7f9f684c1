"""regrasp_viewer viewer_node: a live 3D view of a session in the browser (viser).

A node like any other: it subscribes to the session's topics and draws, at a bounded
rate, the robot at its current joint state (its URDF meshes), the object model growing as
views are merged, the current view's cloud, and the markers of the planner (view sphere,
candidates, chosen handover) and of perception (views done), all in base_link. The web
client comes with the viser wheel: nothing is fetched from the internet. SessionScene
(core/scene.py) does the geometry; this module only converts and draws.
"""
from __future__ import annotations

import os
import threading
import time

import numpy as np
import rclpy
from geometry_msgs.msg import TransformStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from regrasp_common.conversions import ConversionError, cloud_to_arrays
from regrasp_common.core.transforms import matrix_to_quaternion
from regrasp_perception import conversions as pconv
from regrasp_perception.recording import VIEW_CLOUD_TOPIC, VIEW_JOINT_STATE_TOPIC

from . import conversions as conv
from .core.scene import SessionScene, display_meshes, mesh_cache_dir

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

PARAMS = {
    "host": ("127.0.0.1", "address the web server listens on (0.0.0.0 = every interface)"),
    "port": (8080, "TCP port of the web page (http://host:port)"),
    "robot_rate": (10.0, "Hz (wall clock); robot pose updates sent to the browser at most this often"),
    "robot_max_triangles": (60000, "triangles of the robot's meshes sent to the browser in all (each mesh decimated "
                                   "in proportion to its size; 0 = the full meshes, ~205k for TALOS): a browser "
                                   "without a GPU draws every frame in software"),
    "mesh_cache_dir": ("", "directory where the decimated robot meshes are kept between starts (empty: "
                           "$XDG_CACHE_HOME/regrasp/display_meshes, else ~/.cache/...; 'none' = decimate at "
                           "every start)"),
    "niceness": (10, "scheduling niceness of the viewer's threads (0 = as the other nodes, 19 = the lowest): "
                     "on a busy machine the session's nodes get the CPU first and the page updates later"),
    "shadows": (False, "whether the robot casts shadows on the page (a shadow map draws the scene once more per frame)"),
    "model_point_size": (0.004, "m; drawn size of the model's points"),
    "view_point_size": (0.003, "m; drawn size of the current view's points"),
    "max_view_points": (20000, "points of the current view drawn at most (evenly subsampled)"),
    "camera_position": ([1.5, -1.1, 0.7], "m, base_link; where a new browser tab's camera starts"),
    "camera_look_at": ([0.3, 0.0, 0.0], "m, base_link; the point it looks at"),
    "show_robot": (True, "initial state of the page's 'robot' checkbox"),
    "show_model": (True, "initial state of the page's 'model' checkbox"),
    "show_view_cloud": (True, "initial state of the page's 'current view' checkbox"),
    "show_markers": (True, "initial state of the page's 'views and grasps' checkbox"),
    "show_object_axes": (True, "whether the object frame's axes (5 cm) are drawn"),
}
# A link (or the object) that moved less than this since the pose last sent is not sent again:
# 0.5 mm, and 0.5 mrad in each rotation matrix entry, are below what a page shows.
SAME_POSE = 5e-4
LAYERS = {"robot": "robot", "model": "model", "view_cloud": "current view", "markers": "views and grasps"}


def _wxyz(T: np.ndarray) -> tuple:
    x, y, z, w = (float(v) for v in matrix_to_quaternion(T))
    return (w, x, y, z)


def _lower_priority(niceness: int, log) -> None:
    """Every thread of this process (DDS, executor, web server) to `niceness`; threads
    started later inherit it. Linux keeps a niceness per thread, hence /proc/self/task."""
    if niceness <= 0:
        return
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        tids = [0]
    for tid in tids:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, max(niceness, os.getpriority(os.PRIO_PROCESS, tid)))
        except OSError as exc:
            log.warning(f"cannot lower the viewer's priority: {exc}")
            return


class ViewerNode(Node):
    def __init__(self):
        super().__init__("regrasp_viewer")
        for k, (v, d) in PARAMS.items():
            self.declare_parameter(k, v, ParameterDescriptor(description=d))
        import viser
        self.scene = SessionScene()
        self._lock = threading.Lock()
        self._dirty: set[str] = set()
        self._last_js: JointState | None = None
        self._last_drawn_js: tuple | None = None
        self._link_handles: dict = {}
        self._sent_poses: dict = {}     # link -> the pose the pages were last sent
        self._marker_handles: dict = {}
        host, port = str(self.p("host")), int(self.p("port"))
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.server.scene.set_up_direction("+z")
        self.server.scene.configure_default_lights(cast_shadow=bool(self.p("shadows")))
        self.server.initial_camera.position = tuple(float(v) for v in self.p("camera_position"))
        self.server.initial_camera.look_at = tuple(float(v) for v in self.p("camera_look_at"))
        self._show = {}
        for key, label in LAYERS.items():
            box = self.server.gui.add_checkbox(label, bool(self.p(f"show_{key}")))
            self._show[key] = box.value
            box.on_update(lambda event, k=key, b=box: self._toggle(k, b.value))
        self._robot_root = self.server.scene.add_frame("/robot", show_axes=False, visible=self._show["robot"])
        self._model_handle = None
        self._view_handle = None
        self.server.scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, plane="xy")
        self._object_handle = self.server.scene.add_frame("/object", show_axes=bool(self.p("show_object_axes")),
                                                          axes_length=0.05,
                                                          axes_radius=0.002, visible=False)
        # The port bound: viser takes the next free one when `port` is in use (0: any free port).
        self.url = f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"
        self.create_subscription(String, "/robot_description", self._on_description, LATCHED)
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, 10)
        self.create_subscription(TransformStamped, "/regrasp/perception/object_frame", self._on_object, LATCHED)
        self.create_subscription(PointCloud2, "/regrasp/perception/model", self._on_model, LATCHED)
        self.create_subscription(PointCloud2, VIEW_CLOUD_TOPIC, self._on_view_cloud, RELIABLE)
        self.create_subscription(JointState, VIEW_JOINT_STATE_TOPIC, self._on_view_js, RELIABLE)
        self.create_subscription(MarkerArray, "/regrasp/planner/markers",
                                 lambda m: self._on_markers(m, "planner"), LATCHED)
        self.create_subscription(MarkerArray, "/regrasp/perception/markers",
                                 lambda m: self._on_markers(m, "perception"), LATCHED)
        self.create_timer(1.0 / max(float(self.p("robot_rate")), 0.1), self._draw)
        _lower_priority(int(self.p("niceness")), self.get_logger())
        self.get_logger().info(f"live view at {self.url}")

    def p(self, name):
        return self.get_parameter(name).value

    # -- inputs (cheap: conversions only; drawing happens in _draw) ---------------------------
    def _on_description(self, msg: String) -> None:
        try:
            with self._lock:
                skipped = self.scene.set_robot(msg.data)
        except Exception as exc:  # a bad description must not kill the node
            self.get_logger().error(f"cannot build the robot model from /robot_description: {exc}")
            return
        if skipped:
            self.get_logger().warning(f"{len(skipped)} visual meshes are not local files: {skipped[:3]}")
        self._load_robot()

    def _on_joint_state(self, msg: JointState) -> None:
        self._last_js = msg   # converted at the drawing rate only

    def _on_object(self, msg: TransformStamped) -> None:
        try:
            T = conv.transform_to_matrix(msg)
        except ValueError as exc:
            self.get_logger().warning(f"object frame ignored: {exc}")
            return
        with self._lock:
            self.scene.set_object_frame(msg.header.frame_id, T)

    def _on_model(self, msg: PointCloud2) -> None:
        try:
            pts, cols = cloud_to_arrays(msg)
        except ConversionError as exc:
            self.get_logger().warning(f"model cloud ignored: {exc}")
            return
        with self._lock:
            self.scene.set_model(pts, cols)
            self._dirty.add("model")

    def _on_view_cloud(self, msg: PointCloud2) -> None:
        try:
            pts, cols = cloud_to_arrays(msg)
        except ConversionError as exc:
            self.get_logger().warning(f"view cloud ignored: {exc}")
            return
        ok = np.all(np.isfinite(pts), axis=1)
        pts, cols = pts[ok], (None if cols is None else cols[ok])
        n = int(self.p("max_view_points"))
        if len(pts) > n > 0:
            idx = np.linspace(0, len(pts) - 1, n).astype(int)
            pts, cols = pts[idx], (None if cols is None else cols[idx])
        self._view_input(lambda: self.scene.set_view_cloud(pconv.stamp_to_ns(msg.header.stamp),
                                                            msg.header.frame_id, pts, cols))

    def _on_view_js(self, msg: JointState) -> None:
        self._view_input(lambda: self.scene.set_view_joint_state(pconv.stamp_to_ns(msg.header.stamp),
                                                                  msg.name, msg.position))

    def _view_input(self, fn) -> None:
        try:
            with self._lock:
                if fn():
                    self._dirty.add("view")
        except ValueError as exc:
            self.get_logger().warning(f"view cloud not placed: {exc}")

    def _on_markers(self, msg: MarkerArray, source: str) -> None:
        draw, deleted = conv.markers_to_primitives(msg, source)
        with self._lock:
            self.scene.set_markers(source, draw, deleted)
            self._dirty.add("markers")

    # -- drawing ------------------------------------------------------------------------------
    def _load_robot(self) -> None:
        t0 = time.perf_counter()
        for h in self._link_handles.values():
            h.remove()
        self._link_handles = {}
        self._sent_poses, self._last_drawn_js = {}, None    # the new robot's links get their poses
        visuals = self.scene.visuals
        for v in visuals:
            if v.link not in self._link_handles:
                self._link_handles[v.link] = self.server.scene.add_frame(f"/robot/{v.link}", show_axes=False,
                                                                         visible=False)
        meshes, errors = display_meshes(visuals, int(self.p("robot_max_triangles")),
                                        mesh_cache_dir(str(self.p("mesh_cache_dir"))))
        for e in errors:
            self.get_logger().warning(e)
        shadows = bool(self.p("shadows"))
        for i, V, F in meshes:
            v = visuals[i]
            self.server.scene.add_mesh_simple(f"/robot/{v.link}/visual_{i}", V.astype(np.float32),
                                              F.astype(np.uint32), color=(180, 180, 185),
                                              position=v.origin[:3, 3], wxyz=_wxyz(v.origin),
                                              cast_shadow=shadows, receive_shadow=shadows)
        self.get_logger().info(f"robot drawn: {len(meshes)} meshes of {len(self._link_handles)} links, "
                               f"{sum(len(F) for _, _, F in meshes)} triangles ({time.perf_counter() - t0:.1f} s)")

    def _draw(self) -> None:
        js = self._last_js
        with self._lock:
            if js is not None and (js.name, tuple(js.position)) == self._last_drawn_js:
                js = None               # the robot stands still: nothing to compute or send
            if js is not None:
                self._last_drawn_js = (js.name, tuple(js.position))
                try:
                    self.scene.set_joint_state(js.name, js.position)
                except ValueError as exc:
                    self.get_logger().warning(f"joint state ignored: {exc}", throttle_duration_sec=10.0)
            self._last_js = None
            poses = dict(self.scene.link_poses)
            T_obj = self.scene.object_pose()
            dirty, self._dirty = self._dirty, set()
            model = self.scene.model if "model" in dirty else None
            view = self.scene.view_cloud if "view" in dirty else None
            prims = list(self.scene.primitives.values()) if "markers" in dirty else None
        srv = self.server.scene
        with self.server.atomic():
            if js is not None:
                # Only links that moved: every change is a message to every open page, and
                # while one arm moves most links (legs, torso, the other arm) stand still.
                for link, h in self._link_handles.items():
                    T, sent = poses.get(link), self._sent_poses.get(link)
                    if T is None or (sent is not None and np.allclose(T, sent, atol=SAME_POSE)):
                        continue
                    h.position, h.wxyz = T[:3, 3], _wxyz(T)
                    if sent is None:
                        h.visible = True
                    self._sent_poses[link] = T
            sent = self._sent_poses.get("/object")
            if T_obj is not None and (sent is None or not np.allclose(T_obj, sent, atol=SAME_POSE)):
                self._object_handle.position, self._object_handle.wxyz = T_obj[:3, 3], _wxyz(T_obj)
                if sent is None:
                    self._object_handle.visible = True
                self._sent_poses["/object"] = T_obj
            if model is not None:
                self._model_handle = srv.add_point_cloud(
                    "/object/model", model[0].astype(np.float32), model[1],
                    point_size=float(self.p("model_point_size")), point_shape="rounded", visible=self._show["model"])
            if view is not None:
                self._view_handle = srv.add_point_cloud(
                    "/view_cloud", view[0].astype(np.float32), view[1], point_size=float(self.p("view_point_size")),
                    point_shape="square", visible=self._show["view_cloud"])
            if prims is not None:
                self._draw_markers(prims)

    def _toggle(self, layer: str, on: bool) -> None:
        self._show[layer] = on
        handles = {"robot": [self._robot_root], "model": [self._model_handle], "view_cloud": [self._view_handle],
                   "markers": list(self._marker_handles.values())}[layer]
        for h in handles:
            if h is not None:
                h.visible = on

    def _draw_markers(self, prims) -> None:
        """Markers in frame `object` follow the object, those in a robot link follow the link,
        the rest are in base_link; markers gone from the scene are removed."""
        srv = self.server.scene
        keep = {}
        for p in prims:
            if len(p.points) == 0:
                continue
            parent = ("/object" if p.frame == "object" else
                      f"/robot/{p.frame}" if p.frame in self._link_handles else "")
            name = f"{parent}/markers/{p.key[0]}_{p.key[1]}_{p.key[2]}"
            rgb = np.clip(p.colors[:, :3], 0, 1)
            if p.kind == "spheres":
                keep[name] = srv.add_point_cloud(name, p.points.astype(np.float32), rgb,
                                                 point_size=max(p.size, 0.002), point_shape="circle",
                                                 visible=self._show["markers"])
            else:
                n = len(p.points) // 2
                keep[name] = srv.add_line_segments(name, p.points[: 2 * n].reshape(n, 2, 3),
                                                   rgb[: 2 * n].reshape(n, 2, 3), thickness=max(p.size, 0.001),
                                                   visible=self._show["markers"])
        for name, h in self._marker_handles.items():
            if name not in keep:
                h.remove()
        self._marker_handles = keep

    def destroy_node(self):
        try:
            self.server.stop()
        finally:
            super().destroy_node()


def main(args=None):
    rclpy.init(args=args)
    node = ViewerNode()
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
