"""regrasp_planner node: views for the current grasp, and the next grasp.

Thin by design: declares parameters, builds the core Planner from
/robot_description, converts messages and calls the core.
"""
from __future__ import annotations

import os
import traceback
import xml.etree.ElementTree as ET

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from regrasp_interfaces.msg import ObservationGraph
from regrasp_interfaces.srv import PlanNextGrasp, PlanViews

from . import conversions as cv
from .core.planner import Planner, PlannerConfig, PlannerInputError
from .core.urdf_geometry import mesh_path

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)

PARAMS = {
    # name: (default, description)
    "selector": ("paper", "Next-grasp selector used when a request leaves it empty."),
    "srdf_file": ("", "SRDF with the disabled collision pairs; empty: the SRDF beside the URDF's robot "
                      "data (srdf/<robot>.srdf), or /robot_description_semantic when published."),
    "view.min_distance": (0.5, "Minimum camera distance from the object center (m), paper: 0.5."),
    "view.max_distance": (0.9, "Maximum camera distance from the object center (m)."),
    "view.restarts": (2, "Random restarts per view IK after the warm starts fail."),
    "view.max_iterations": (60, "DLS iterations per view IK attempt."),
    "grasps.max_candidates": (40, "Grasp candidates kept per planning call (graph nodes = 2x)."),
    "grasps.samples": (400, "Contact samples drawn on the hull."),
    "grasps.approaches": (8, "Approach directions tried around each closing axis."),
    "grasps.friction": (0.4, "Friction coefficient of the antipodal test (cone half-angle atan(mu))."),
    "grasps.max_com_offset": (0.035, "Largest distance (m) from the model's centroid to a grasp's contact line "
                                     "(the object pivots about it); relaxed only when nothing else fits."),
    "grasps.relaxed_com_band": (0.005, "When max_com_offset is relaxed, handovers are tried nearer the center first, "
                                       "in bands this wide (m; the selector's order within a band)."),
    "grasps.min_contact_support": (0.12, "Fraction of every fingertip's face the model must cover at the planned "
                                         "contact (no rims, thin walls, edges); relaxed only when nothing else fits."),
    "grasps.min_contact_floor": (0.02, "Fraction every fingertip must still cover when min_contact_support is "
                                       "relaxed (a fingertip over nothing closes on air); dropped last."),
    "grasps.wall_tries": (1000, "Samples drawn for grasps across a wall (a bowl's rim, a fingertip inside the hull), "
                                "joined to the hull's grasps when those alone fail (0 = none)."),
    "grasps.wall_max": (20, "Most grasps across a wall kept per planning call (0 = none)."),
    "grasps.depths": ([0.02, 0.01, 0.0], "How much deeper than the fingertip pads' centers (m) a grasp's contacts "
                                         "are tried, deepest collision-free kept (deeper holds better)."),
    "grasps.max_overhang": (0.015, "Largest distance (m) of the model's centroid past the contact line along the "
                                   "fingers, with broad contacts; relaxed with them when nothing else fits."),
    "handover.approach_distance": (0.08, "Back-off of the receiving/releasing hand along its fingers (m)."),
    "handover.hand_clearance": (0.004, "Clearance (m) the two hands keep from each other in planned postures and "
                                       "motions (encoder bias puts the real hands a few mm off the model's)."),
    "handover.unchecked_after_each_limit": (False, "Plans whose motions are checked against the other arm only "
                                                   "(they may brush the object) right after each center-of-mass limit's "
                                                   "rounds; false: only once every round with checked motions failed."),
    "handover.restarts": (2, "Random restarts per handover IK."),
    "handover.center_tolerance": (0.08, "How far the object center may be from the handover point (m)."),
    "graph.full": (False, "Compute every edge of the graph (slow) instead of the current node's only."),
    "min_model_points": (30, "Fewer model points than this: no candidate."),
    "time_budget": (25.0, "Seconds of planning after which no further round of candidates starts and a round stops "
                          "at its first handover; every search stops at 1.6 times it. Keep 1.6 times it below the "
                          "executive's planning timeout."),
    "max_plans": (5, "Ranked handover plans returned (choice + alternatives)."),
    "graph.dump_dir": ("", "When set, every planned graph is also written there as JSON and Graphviz .dot."),
}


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
        for k, (v, d) in PARAMS.items():
            self.declare_parameter(k, v, ParameterDescriptor(description=d))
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
        self.get_logger().info("waiting for /robot_description")

    def p(self, name):
        return self.get_parameter(name).value

    def _config(self) -> PlannerConfig:
        return PlannerConfig(
            view_min_distance=float(self.p("view.min_distance")), view_max_distance=float(self.p("view.max_distance")),
            view_restarts=int(self.p("view.restarts")), view_max_iterations=int(self.p("view.max_iterations")),
            max_candidates=int(self.p("grasps.max_candidates")), grasp_samples=int(self.p("grasps.samples")),
            approaches=int(self.p("grasps.approaches")), friction=float(self.p("grasps.friction")),
            max_com_offset=float(self.p("grasps.max_com_offset")),
            relaxed_com_band=float(self.p("grasps.relaxed_com_band")),
            min_contact_support=float(self.p("grasps.min_contact_support")),
            min_contact_floor=float(self.p("grasps.min_contact_floor")),
            wall_grasp_tries=int(self.p("grasps.wall_tries")), wall_grasp_max=int(self.p("grasps.wall_max")),
            grasp_depths=self._depths(), max_overhang=float(self.p("grasps.max_overhang")),
            approach_distance=float(self.p("handover.approach_distance")),
            hand_clearance=float(self.p("handover.hand_clearance")),
            handover_restarts=int(self.p("handover.restarts")),
            unchecked_after_each_limit=bool(self.p("handover.unchecked_after_each_limit")),
            handover_center_tolerance=float(self.p("handover.center_tolerance")),
            min_model_points=int(self.p("min_model_points")), full_graph=bool(self.p("graph.full")),
            time_budget=float(self.p("time_budget")),
            default_selector=str(self.p("selector")))

    def _depths(self) -> tuple:
        depths = tuple(float(d) for d in self.p("grasps.depths"))
        if not depths or any(not 0.0 <= d <= 0.05 for d in depths):
            self.get_logger().error(f"grasps.depths {list(depths)} must be 1+ values in [0, 0.05] m; "
                                    f"using {list(PlannerConfig.grasp_depths)}")
            return tuple(PlannerConfig.grasp_depths)
        return depths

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
        from .core import visibility  # noqa: F401  (warm the ray caster's import now, not in a call)
        import open3d  # noqa: F401
        g = self.planner.grippers["left"]
        self.get_logger().info(f"robot model ready ({len(self.planner.robot.joint_names)} joints, gripper opens "
                               f"{g.max_width * 1000:.0f} mm at {g.open_position:.2f} rad)")

    # -- services ----------------------------------------------------------------------------
    def _plan_views(self, req: PlanViews.Request, res: PlanViews.Response):
        if self.planner is None:
            res.success, res.message = False, "robot model not received yet (/robot_description)"
            return res
        try:
            g = cv.grasp_to_held(req.grasp)
            q = cv.joint_state_to_q(self.planner.robot, req.joint_state, self.planner.rest_configuration())
            pts, _ = cv.cloud_to_numpy(req.model)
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
            pts, _ = cv.cloud_to_numpy(req.model)
            cur = cv.grasp_to_held(req.current)
            hist = [cv.grasp_to_held(h) for h in req.history]
            q = cv.joint_state_to_q(self.planner.robot, req.joint_state, self.planner.rest_configuration())
            out = self.planner.plan_next_grasp(pts, cur, hist, req.selector, int(req.seed), q,
                                               max_plans=int(self.p("max_plans")))
            res.success, res.message = out.success, out.message
            res.plans = [cv.plan_to_msg(p) for p in out.plans]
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
    node = PlannerNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
