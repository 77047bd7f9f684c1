"""The package's one message <-> numpy module (TF and markers)."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TransformStamped
from regrasp_common.conversions import ConversionError, pose_msg_to_matrix
from regrasp_common.core.transforms import matrix_to_quaternion, quaternion_to_matrix


def transform_msg(parent: str, child: str, T: np.ndarray, stamp) -> TransformStamped:
    m = TransformStamped()
    m.header.frame_id, m.header.stamp, m.child_frame_id = parent, stamp, child
    t = m.transform.translation
    t.x, t.y, t.z = (float(v) for v in np.asarray(T)[:3, 3])
    r = m.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in matrix_to_quaternion(T))
    return m


def transform_to_matrix(m) -> np.ndarray:
    """4x4 from a TransformStamped (or its .transform); raises ValueError on a bad quaternion."""
    tf = getattr(m, "transform", m)
    q = tf.rotation
    n = np.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2)
    if not np.isfinite(n) or abs(n - 1.0) > 1e-3:
        raise ValueError(f"transform rotation is not a unit quaternion (norm {n:.4f})")
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix([q.x, q.y, q.z, q.w])
    T[:3, 3] = [tf.translation.x, tf.translation.y, tf.translation.z]
    return T


# -- markers -> primitives (the live viewer) ---------------------------------------------------
def _pose_matrix(pose) -> np.ndarray:
    """A marker's pose; identity for one without a rotation (an all-zero quaternion)."""
    try:
        return pose_msg_to_matrix(pose)
    except ConversionError:
        return np.eye(4)


def markers_to_primitives(msg, source: str):
    """(primitives to draw, keys to delete) from a visualization_msgs/MarkerArray. Sphere
    lists, spheres, line lists/strips and arrows are drawn; other types are skipped."""
    from visualization_msgs.msg import Marker

    from .core.scene import Primitive
    draw, deleted = [], []
    for m in msg.markers:
        key = (source, m.ns, int(m.id))
        if m.action == Marker.DELETEALL:
            deleted.append((source, None, None))
            continue
        if m.action == Marker.DELETE:
            deleted.append(key)
            continue
        T = _pose_matrix(m.pose)
        base = np.array([m.color.r, m.color.g, m.color.b, m.color.a], float)
        pts = np.array([[p.x, p.y, p.z] for p in m.points], float).reshape(-1, 3)
        cols = (np.array([[c.r, c.g, c.b, c.a] for c in m.colors], float) if len(m.colors) == len(pts)
                and len(pts) else np.tile(base, (len(pts), 1)))
        if m.type in (Marker.SPHERE_LIST, Marker.LINE_LIST, Marker.LINE_STRIP):
            pts = pts @ T[:3, :3].T + T[:3, 3]
            if m.type == Marker.LINE_STRIP and len(pts) >= 2:
                idx = np.repeat(np.arange(len(pts)), 2)[1:-1]
                pts, cols = pts[idx], cols[idx]
            kind = "spheres" if m.type == Marker.SPHERE_LIST else "lines"
            draw.append(Primitive(key, kind, m.header.frame_id, pts, cols, float(m.scale.x)))
        elif m.type == Marker.SPHERE:
            draw.append(Primitive(key, "spheres", m.header.frame_id, T[None, :3, 3], base[None],
                                  float(m.scale.x)))
        elif m.type == Marker.ARROW and len(pts) == 0:
            tip = T[:3, 3] + float(m.scale.x) * T[:3, 0]
            draw.append(Primitive(key, "lines", m.header.frame_id, np.array([T[:3, 3], tip]),
                                  np.tile(base, (2, 1)), float(m.scale.y)))
    return draw, deleted
