"""The planner's only message <-> numpy module (poses and clouds through the shared
codec, regrasp_common.conversions)."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Vector3
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header

from regrasp_common.conversions import cloud_to_arrays, matrix_to_pose_msg, pose_msg_to_matrix
from regrasp_common.core.pointcloud import finite_points
from regrasp_common.core.robot_model import RobotModel
from regrasp_interfaces.msg import Grasp, HandoverPlan, ObservationGraph, ViewPoint

from .core.graph import Node
from .core.graph import ObservationGraph as CoreGraph
from .core.planner import HandoverPlanData
from .core.selectors import HeldGrasp
from .core.view_sphere import ViewSolution


def model_points(msg: PointCloud2) -> np.ndarray:
    """(N, 3) float64 points of a model cloud, non-finite points dropped."""
    return finite_points(cloud_to_arrays(msg)[0])[0]


# -- grasps, joints ------------------------------------------------------------------------------
def grasp_to_held(g: Grasp) -> HeldGrasp:
    return HeldGrasp(pose_msg_to_matrix(g.pose), g.arm, float(g.width), int(g.id))


def node_to_grasp(n: Node, id_override: int | None = None) -> Grasp:
    return Grasp(id=int(n.grasp_id if id_override is None else id_override), arm=n.arm,
                 pose=matrix_to_pose_msg(n.pose), width=float(n.width), score=float(max(n.score, 0.0)))


def joint_state_to_q(model: RobotModel, js: JointState, base: np.ndarray) -> np.ndarray:
    """q from a JointState (unknown names skipped; missing joints keep `base`)."""
    if len(js.name) != len(js.position):
        raise ValueError(f"joint_state has {len(js.name)} names but {len(js.position)} positions")
    return model.configuration(list(js.name), list(js.position), base=base)


# -- planner outputs --------------------------------------------------------------------------------
def view_to_msg(model: RobotModel, v: ViewSolution, joint_names: list[str]) -> ViewPoint:
    return ViewPoint(view_index=int(v.index),
                     direction=Vector3(x=float(v.direction[0]), y=float(v.direction[1]), z=float(v.direction[2])),
                     distance=float(v.distance), joint_names=list(joint_names),
                     positions=[float(x) for x in model.positions(v.q, joint_names)],
                     visible_fraction=float(v.visible_fraction))


def plan_to_msg(p: HandoverPlanData) -> HandoverPlan:
    return HandoverPlan(grasp=node_to_grasp(p.node), joint_names=list(p.joint_names),
                        handover_positions=[float(x) for x in p.handover],
                        approach_positions=[float(x) for x in p.approach],
                        retreat_positions=[float(x) for x in p.retreat],
                        expected_gripper_position=float(p.expected_gripper_position),
                        predicted_update_ratio=float(p.predicted_update_ratio),
                        predicted_unseen_fraction=float(p.predicted_unseen_fraction))


def graph_to_msg(g: CoreGraph, frame_id: str = "object", stamp=None,
                 reachable_views: dict[int, int] | None = None, current_id: int | None = None) -> ObservationGraph:
    msg = ObservationGraph()
    msg.header = Header(frame_id=frame_id)
    if stamp is not None:
        msg.header.stamp = stamp
    rv = reachable_views or {}
    # The current grasp (grasp_id < 0 in the core graph) keeps the id the caller gave it.
    msg.nodes = [node_to_grasp(n, (current_id or 0) if n.grasp_id < 0 else None) for n in g.nodes]
    msg.reachable_views = [int(rv.get(n.index, 0)) for n in g.nodes]
    msg.edge_from = [int(e.a) for e in g.edges]
    msg.edge_to = [int(e.b) for e in g.edges]
    return msg


# -- markers (RViz, the live viewer) ----------------------------------------------------------
# Colors (r, g, b, a) shared by RViz and the live viewer, which draws these same markers.
VIEW_COLORS = {"reachable": (0.15, 0.75, 0.25, 0.9), "unreachable": (0.85, 0.15, 0.15, 0.6)}
ARM_COLORS = {"left": (0.2, 0.45, 0.95, 0.7), "right": (0.95, 0.55, 0.1, 0.7)}
CHOSEN_COLOR = (1.0, 0.9, 0.0, 1.0)
VIEW_MARKER_DIAMETER = 0.04   # m


def _marker(ns: str, mid: int, kind: int, frame_id: str, stamp, color, scale) -> "Marker":
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header = Header(frame_id=frame_id)
    if stamp is not None:
        m.header.stamp = stamp
    m.pose.orientation.w = 1.0
    m.scale = Vector3(x=float(scale[0]), y=float(scale[1]), z=float(scale[2]))
    m.color = ColorRGBA(r=float(color[0]), g=float(color[1]), b=float(color[2]), a=float(color[3]))
    return m


def _points(xyz: np.ndarray) -> list:
    return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(xyz, float).reshape(-1, 3)]


def view_sphere_markers(reachable: list[ViewSolution], unreachable: list[int], center: np.ndarray,
                        directions: np.ndarray, min_distance: float, frame_id: str = "object", stamp=None):
    """The view sphere of one grasp (namespace "view_sphere"): the reachable views' camera
    positions (green, id 0) and the unreachable faces at the minimum camera distance (red,
    id 1), both in the object frame. Views done are drawn by perception's markers."""
    from visualization_msgs.msg import Marker, MarkerArray
    d = VIEW_MARKER_DIAMETER
    ok = _marker("view_sphere", 0, Marker.SPHERE_LIST, frame_id, stamp, VIEW_COLORS["reachable"], (d, d, d))
    ok.points = _points([v.camera_in_object[:3, 3] for v in reachable])
    bad = _marker("view_sphere", 1, Marker.SPHERE_LIST, frame_id, stamp, VIEW_COLORS["unreachable"], (d, d, d))
    c = np.asarray(center, float)
    bad.points = _points([c + min_distance * np.asarray(directions[i], float) for i in unreachable])
    return MarkerArray(markers=[ok, bad])


def grasp_markers(nodes: list[Node], chosen: Node | None, grippers: dict, frame_id: str = "object", stamp=None):
    """Grasp candidates (namespace "candidates", one line list, colored by arm) and the
    chosen handover's grasp (namespace "handover", thicker, yellow), as hand sketches in the
    object frame (GripperModel.glyph)."""
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray
    cand = _marker("candidates", 0, Marker.LINE_LIST, frame_id, stamp, (1, 1, 1, 0.7), (0.002, 0, 0))
    for n in nodes:
        seg = grippers[n.arm].glyph(n.width)
        T = np.asarray(n.pose, float)
        cand.points += _points(seg @ T[:3, :3].T + T[:3, 3])
        col = ColorRGBA(**dict(zip("rgba", map(float, ARM_COLORS[n.arm]))))
        cand.colors += [col] * len(seg)
    out = [cand]
    pick = _marker("handover", 0, Marker.LINE_LIST, frame_id, stamp, CHOSEN_COLOR, (0.006, 0, 0))
    if chosen is not None:
        seg = grippers[chosen.arm].glyph(chosen.width)
        T = np.asarray(chosen.pose, float)
        pick.points = _points(seg @ T[:3, :3].T + T[:3, 3])
    else:
        pick.action = Marker.DELETE
    out.append(pick)
    return MarkerArray(markers=out)
