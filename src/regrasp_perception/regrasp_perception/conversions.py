"""The package's one message <-> numpy module.

PointCloud2 and Pose go through the shared codec (regrasp_common.conversions), whose
readers only use attribute access: they work on rclpy messages and on rosbags'
deserialized messages alike -- which is what lets the offline rebuild go through
exactly the same conversion as the node.
"""
from __future__ import annotations

import numpy as np
from regrasp_common.conversions import (ConversionError, arrays_to_cloud, cloud_to_arrays,  # noqa: F401
                                        matrix_to_pose_msg, pose_msg_to_matrix)


def joint_state_arrays(msg) -> tuple[list[str], np.ndarray]:
    names = list(msg.name)
    pos = np.asarray(list(msg.position), dtype=float)
    if len(names) != len(pos):
        raise ConversionError(f"joint state has {len(names)} names but {len(pos)} positions")
    return names, pos


def stamp_to_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def matrix_to_list(T: np.ndarray) -> list:
    return [[float(x) for x in row] for row in np.asarray(T)]


def object_frame_msg(hand_frame: str, object_frame: str, hand_in_object: np.ndarray, stamp):
    """The object frame as a TransformStamped child of the holding hand's frame:
    hand -> object = inv(hand_in_object) (CONVENTIONS.md), for TF and the live viewer."""
    from geometry_msgs.msg import TransformStamped
    T = np.linalg.inv(np.asarray(hand_in_object, float))
    p = matrix_to_pose_msg(T)
    m = TransformStamped()
    m.header.frame_id, m.header.stamp, m.child_frame_id = hand_frame, stamp, object_frame
    m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = (
        p.position.x, p.position.y, p.position.z)
    m.transform.rotation = p.orientation
    return m


def model_markers(frame_id: str, stamp, crop_center, crop_radius: float, hand_in_object: np.ndarray | None,
                  text: str, cameras_done: np.ndarray | None = None):
    """RViz markers in the object frame: the crop sphere, the holding hand, a status text and
    the camera positions of the views merged so far ("views_done", blue)."""
    from visualization_msgs.msg import Marker, MarkerArray
    out = MarkerArray()

    def base(mid: int, mtype: int, ns: str) -> Marker:
        m = Marker()
        m.header.frame_id, m.header.stamp = frame_id, stamp
        m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
        m.pose.orientation.w = 1.0
        m.frame_locked = True   # follows the object as the hand moves
        return m

    s = base(0, Marker.SPHERE, "crop")
    s.pose.position.x, s.pose.position.y, s.pose.position.z = map(float, crop_center)
    s.scale.x = s.scale.y = s.scale.z = 2.0 * float(crop_radius)
    s.color.r, s.color.g, s.color.b, s.color.a = 0.3, 0.6, 1.0, 0.08
    out.markers.append(s)
    if hand_in_object is not None:
        a = base(1, Marker.ARROW, "holding_hand")
        a.pose = matrix_to_pose_msg(hand_in_object @ _rot_y(np.pi / 2))   # arrow x -> hand -z (fingers)
        a.scale.x, a.scale.y, a.scale.z = 0.1, 0.008, 0.008
        a.color.r, a.color.g, a.color.b, a.color.a = 1.0, 0.5, 0.0, 0.9
        out.markers.append(a)
    t = base(2, Marker.TEXT_VIEW_FACING, "status")
    t.pose.position.x, t.pose.position.y = float(crop_center[0]), float(crop_center[1])
    t.pose.position.z = float(crop_center[2]) + crop_radius
    t.scale.z = 0.02
    t.color.r = t.color.g = t.color.b = t.color.a = 1.0
    t.text = text
    out.markers.append(t)
    from geometry_msgs.msg import Point
    d = base(3, Marker.SPHERE_LIST, "views_done")
    d.scale.x = d.scale.y = d.scale.z = 0.05
    d.color.r, d.color.g, d.color.b, d.color.a = 0.2, 0.4, 1.0, 0.9
    for c in (np.empty((0, 3)) if cameras_done is None else np.asarray(cameras_done, float).reshape(-1, 3)):
        d.points.append(Point(x=float(c[0]), y=float(c[1]), z=float(c[2])))
    out.markers.append(d)
    return out


def _rot_y(a: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 0], T[0, 2], T[2, 0], T[2, 2] = np.cos(a), np.sin(a), -np.sin(a), np.cos(a)
    return T
