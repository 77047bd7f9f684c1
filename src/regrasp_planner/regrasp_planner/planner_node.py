"""regrasp_planner node: views for the current grasp, and the next grasp.

Thin by design: declares parameters, builds the core Planner from
/robot_description, converts messages and calls the core.
"""
from __future__ import annotations

import collections
import dataclasses
import os
import traceback
import xml.etree.ElementTree as ET

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from regrasp_common.conversions import ConversionError, wrench_msg_to_arrays
from regrasp_common.core.robot import ARMS, mesh_path
from regrasp_common.core.wrist_load import WristLoadError, WristLoadModel
from regrasp_interfaces.msg import ObservationGraph
from regrasp_interfaces.srv import PlanNextGrasp, PlanViews

from . import conversions as cv
from regrasp_sim.parameter_spec import from_values
from regrasp_sim.ros_parameters import NodeParameters, node_or_exit

from .core.planner import Planner, PlannerConfig, PlannerInputError

from .parameters import PARAMS, PlannerParams, relations

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)

def _find_srdf(urdf: str) -> str | None:
    """The SRDF beside the robot data the URDF's meshes come from."""
    root = ET.fromstring(urdf)
    name = root.get("name", "")
    for m in root.iter("mesh"):
        fn = mesh_path(m.get("filename", ""))
        if "/meshes/" in fn:
            cand = os.path.join(fn.split("/meshes/")[0], "srdf", f"{name}.srdf")
            if os.path.isfile(cand):
                return cand
    return None


class PlannerNode(Node):
    def __init__(self):
        super().__init__("regrasp_planner")
        # Declared from PlannerParams (parameters.py); a bad value stops the node here with a
        # message naming it. Run-time changes reach the planner through _apply.
        self.params = NodeParameters(self, PARAMS, apply=self._apply, relations=relations)
        self.planner: Planner | None = None
        self.srdf: str | None = None
        self.create_subscription(String, "/robot_description", self._on_urdf, LATCHED)
        self.create_subscription(String, "/robot_description_semantic", self._on_srdf, LATCHED)
        self.graph_pub = self.create_publisher(ObservationGraph, "/regrasp/planner/observation_graph", LATCHED)
        # View sphere, candidates and chosen handover for RViz and the live viewer (frame "object").
        self.marker_pub = self.create_publisher(MarkerArray, "/regrasp/planner/markers", LATCHED)
        self._markers: dict[str, MarkerArray] = {}
        self.create_service(PlanViews, "/regrasp/planner/plan_views", self._plan_views)
        self.create_service(PlanNextGrasp, "/regrasp/planner/plan_next_grasp", self._plan_next_grasp)
        # The held object's weight from the wrist force/torque sensors (the robot waits, still,
        # while it plans): the last readings of each wrist, weighed at the request's joint state.
        self.wrist_load: WristLoadModel | None = None
        self._wrenches = {arm: collections.deque(maxlen=int(self.p("wrist_ft.samples"))) for arm in ARMS}
        for arm in ARMS:
            self.create_subscription(WrenchStamped, f"/wrist_ft/{arm}",
                                     lambda msg, arm=arm: self._on_wrench(arm, msg), 10)
        self.get_logger().info("waiting for /robot_description")

    def p(self, name):
        return self.params[name]

    def _config(self) -> PlannerConfig:
        return from_values(PlannerParams, self.params.values).core()

    def _apply(self, changes: dict) -> None:
        """Run-time parameters the planner reads at each call: its config is updated in place."""
        if self.planner is not None:
            new = from_values(PlannerParams, {**self.params.values, **changes}).core()
            for f in dataclasses.fields(PlannerConfig):
                setattr(self.planner.config, f.name, getattr(new, f.name))

    def _on_srdf(self, msg: String):
        if msg.data and msg.data != self.srdf:
            self.srdf = msg.data
            if self.planner is not None:
                self._build(self.planner.robot.urdf)

    def _on_urdf(self, msg: String):
        if self.planner is not None and self.planner.robot.urdf == msg.data:
            return
        self._build(msg.data)

    def _build(self, urdf: str):
        srdf = self.srdf
        path = self.p("srdf_file") or _find_srdf(urdf)
        if srdf is None and path:
            with open(path) as f:
                srdf = f.read()
        if srdf is None:
            self.get_logger().warn("no SRDF found: only parent/child link pairs are allowed to touch")
        try:
            self.planner = Planner(urdf, srdf, self._config())
        except Exception as e:  # a bad description must not kill the node
            self.get_logger().error(f"cannot build the robot model from /robot_description: {e}")
            return
        try:
            self.wrist_load = WristLoadModel(self.planner.robot)
        except Exception as e:   # a robot without wrist sensors: weights are assumed
            self.wrist_load = None
            self.get_logger().warn(f"no wrist force/torque model ({e}): the held object's weight is assumed "
                                   f"from the model's volume")
        from .core import visibility  # noqa: F401  (warm the ray caster's import now, not in a call)
        import open3d  # noqa: F401
        g = self.planner.grippers["left"]
        self.get_logger().info(f"robot model ready ({len(self.planner.robot.joint_names)} joints, gripper opens "
                               f"{g.max_width * 1000:.0f} mm at {g.open_position:.2f} rad)")

    def _on_wrench(self, arm: str, msg: WrenchStamped) -> None:
        try:
            self._wrenches[arm].append(wrench_msg_to_arrays(msg))
        except ConversionError as e:
            self.get_logger().warn(f"wrist_ft/{arm}: {e}", throttle_duration_sec=5.0)

    def _weigh(self, arm: str, joint_state) -> float | None:
        """The held object's mass (kg): the median over the last wrist readings, or None
        (no sensor, no reading yet, weighing off) and the planner assumes it."""
        if self.wrist_load is None or not self.p("wrist_ft.weigh") or not self._wrenches.get(arm):
            return None
        try:
            mass = self.wrist_load.median_mass(arm, list(joint_state.name), list(joint_state.position),
                                               list(self._wrenches[arm]))
        except WristLoadError as e:
            self.get_logger().warn(f"cannot weigh the object in the {arm} hand: {e}")
            return None
        return max(mass, 0.0)

    # -- services ----------------------------------------------------------------------------
    def _plan_views(self, req: PlanViews.Request, res: PlanViews.Response):
        if self.planner is None:
            res.success, res.message = False, "robot model not received yet (/robot_description)"
            return res
        try:
            g = cv.grasp_to_held(req.grasp)
            q = cv.joint_state_to_q(self.planner.robot, req.joint_state, self.planner.rest_configuration())
            pts = cv.model_points(req.model)
            nv = self.planner.plan_views(g, q, pts if len(pts) else None)
            names = self.planner.view_joint_names[g.arm]
            res.views = [cv.view_to_msg(self.planner.robot, v, names) for v in nv.reachable]
            res.unreachable_views = [int(i) for i in nv.unreachable]
            self._publish_markers("views", cv.view_sphere_markers(
                nv.reachable, nv.unreachable, nv.center, self.planner.views.directions,
                self.planner.views.min_distance, stamp=self.get_clock().now().to_msg()))
            res.success = bool(nv.reachable)
            res.message = (f"{nv.count} of 20 views reachable ({nv.seconds:.2f} s)" if nv.reachable
                           else "no view of the view sphere is reachable for this grasp")
        except (PlannerInputError, ValueError) as e:
            res.success, res.message = False, str(e)
        except Exception as e:
            self.get_logger().error(traceback.format_exc())
            res.success, res.message = False, f"internal error: {e}"
        return res

    def _plan_next_grasp(self, req: PlanNextGrasp.Request, res: PlanNextGrasp.Response):
        if self.planner is None:
            res.success, res.message = False, "robot model not received yet (/robot_description)"
            return res
        try:
            pts = cv.model_points(req.model)
            cur = cv.grasp_to_held(req.current)
            hist = [cv.grasp_to_held(h) for h in req.history]
            q = cv.joint_state_to_q(self.planner.robot, req.joint_state, self.planner.rest_configuration())
            mass = self._weigh(cur.arm, req.joint_state)
            out = self.planner.plan_next_grasp(pts, cur, hist, req.selector, int(req.seed), q,
                                               max_plans=int(self.p("max_plans")), object_mass=mass)
            res.success, res.message = out.success, out.message
            res.plans = [cv.plan_to_msg(p) for p in out.plans]
            res.predicted_unseen_fraction = float(out.predicted_unseen_fraction)
            if out.graph is not None:
                res.graph = cv.graph_to_msg(out.graph, stamp=self.get_clock().now().to_msg(),
                                            reachable_views=out.reachable_views,
                                            current_id=int(req.current.id))
                self.graph_pub.publish(res.graph)
                self._publish_markers("grasps", cv.grasp_markers(
                    out.graph.nodes, out.plans[0].node if out.plans else None, self.planner.grippers,
                    stamp=self.get_clock().now().to_msg()))
                self._dump(out.graph)
            self.get_logger().info(f"plan_next_grasp: {out.message} ({out.seconds:.2f} s)")
        except (PlannerInputError, ValueError) as e:
            res.success, res.message = False, str(e)
        except Exception as e:
            self.get_logger().error(traceback.format_exc())
            res.success, res.message = False, f"internal error: {e}"
        return res


    def _publish_markers(self, part: str, markers: MarkerArray) -> None:
        """Latched depth 1: every message carries all parts, so a late subscriber gets both."""
        self._markers[part] = markers
        self.marker_pub.publish(MarkerArray(markers=[m for a in self._markers.values() for m in a.markers]))

    def _dump(self, graph):
        d = str(self.p("graph.dump_dir"))
        if not d:
            return
        os.makedirs(d, exist_ok=True)
        self._dumps = getattr(self, "_dumps", 0) + 1
        base = os.path.join(d, f"observation_graph_{self._dumps:03d}")
        graph.to_json(base + ".json")
        graph.to_dot(base + ".dot")


def main(args=None):
    rclpy.init(args=args)
    node = node_or_exit(PlannerNode, "regrasp_planner")
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
