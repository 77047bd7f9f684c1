"""Messages <-> the executive core's plain types (the package's only conversion module)."""
from __future__ import annotations

from typing import Optional

import numpy as np
from geometry_msgs.msg import Pose
from regrasp_common.conversions import matrix_to_pose_msg, pose_msg_to_matrix, wrench_msg_to_arrays  # noqa: F401
from regrasp_interfaces.msg import Grasp, HandoverPlan, ModelingResult, ModelingStatus, ViewPoint

from regrasp_executive.core.session import GraspSpec, Handover, SessionStats, View


def hand_in_object_from_msg(p: Pose) -> Optional[np.ndarray]:
    """AddView's hand pose; None for the all-zero pose perception leaves when no grasp is set."""
    q = p.orientation
    if not all(np.isfinite([q.x, q.y, q.z, q.w, p.position.x, p.position.y, p.position.z])) \
            or q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w < 1e-12:
        return None
    return pose_msg_to_matrix(p)


def rgb_from_image_msg(msg) -> np.ndarray:
    """An rgb8 sensor_msgs/Image as an H x W x 3 uint8 array (rows may be padded: step)."""
    if msg.encoding != "rgb8":
        raise ValueError(f"image encoding '{msg.encoding}', expected rgb8")
    if msg.step < 3 * msg.width or len(msg.data) < msg.step * msg.height:
        raise ValueError(f"image of {len(msg.data)} bytes is too short for {msg.height} rows of step {msg.step}")
    rows = np.frombuffer(bytes(msg.data), np.uint8)[:msg.step * msg.height].reshape(msg.height, msg.step)
    return rows[:, :3 * msg.width].reshape(msg.height, msg.width, 3).copy()


def grasp_from_msg(g: Grasp) -> GraspSpec:
    return GraspSpec(arm=g.arm, pose=pose_msg_to_matrix(g.pose), width=g.width, score=g.score, id=g.id)


def grasp_to_msg(g: GraspSpec) -> Grasp:
    return Grasp(id=int(g.id), arm=g.arm, pose=matrix_to_pose_msg(g.pose), width=float(g.width),
                 score=float(g.score))


def view_from_msg(v: ViewPoint) -> View:
    return View(index=int(v.view_index), joint_names=list(v.joint_names), positions=list(v.positions))


def handover_from_msg(h: HandoverPlan) -> Handover:
    return Handover(grasp=grasp_from_msg(h.grasp), joint_names=list(h.joint_names),
                    approach=list(h.approach_positions), handover=list(h.handover_positions),
                    retreat=list(h.retreat_positions),
                    expected_gripper_position=float(h.expected_gripper_position),
                    predicted_update_ratio=float(h.predicted_update_ratio),
                    predicted_unseen_fraction=float(h.predicted_unseen_fraction))


def status_to_msg(s: SessionStats, session_id: str, coverage: float, stamp) -> ModelingStatus:
    m = ModelingStatus()
    m.header.stamp = stamp
    m.session_id = session_id
    m.state = int(s.state)
    m.state_name = s.state.name
    m.regrasps = s.regrasps
    m.grasp_failures = s.grasp_failures
    m.views_captured = s.views_captured
    m.points_in_model = int(s.points_in_model)
    m.last_update_ratio = float(s.last_update_ratio)
    m.coverage_estimate = float(coverage)
    m.active_arm = s.active_arm
    m.elapsed_time = float(s.elapsed()) if s.state != 0 else 0.0
    m.detail = s.detail
    return m


def result_to_msg(summary: dict, session_id: str, stamp) -> ModelingResult:
    r = ModelingResult()
    r.header.stamp = stamp
    r.session_id = session_id
    for key in ("status", "object", "selector", "detail", "output_dir"):
        setattr(r, key, str(summary.get(key, "")))
    for key in ("regrasps", "grasp_failures", "views_captured", "points"):
        setattr(r, key, int(summary.get(key) or 0))
    for key in ("update_ratio_final", "coverage", "chamfer_l1_mm", "f_score_5mm", "sim_time_s", "wall_time_s"):
        v = summary.get(key)
        setattr(r, key, float(v) if v is not None else -1.0)
    r.grasp_sequence = [grasp_to_msg(GraspSpec(arm=g["arm"], pose=np.array(g["pose"]), width=g["width"],
                                               score=g["score"], id=g["id"]))
                        for g in summary.get("grasp_sequence", [])]
    return r
