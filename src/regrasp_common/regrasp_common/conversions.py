"""Messages <-> the shared core's types: poses, point clouds and wrenches (every package's
conversions.py builds on these).

Readers use attribute access only, so they also take rosbags' deserialized messages.
"""
from __future__ import annotations

import numpy as np

from .core.pointcloud import ConversionError, arrays_to_cloud_bytes, cloud_layout, cloud_to_arrays  # noqa: F401
from .core.transforms import matrix_to_pose, pose_to_matrix


def pose_msg_to_matrix(pose) -> np.ndarray:
    """geometry_msgs/Pose -> 4x4; ConversionError (a ValueError) on a zero or non-finite
    quaternion or a non-finite position."""
    p, o = pose.position, pose.orientation
    try:
        return pose_to_matrix([p.x, p.y, p.z], [o.x, o.y, o.z, o.w])
    except ValueError as exc:
        raise ConversionError(f"invalid pose: {exc}") from None


def matrix_to_pose_msg(T: np.ndarray):
    """geometry_msgs/Pose of a 4x4 (quaternion with w >= 0)."""
    from geometry_msgs.msg import Pose
    p, q = matrix_to_pose(T)
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = map(float, p)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = map(float, q)
    return msg


def wrench_msg_to_arrays(msg) -> tuple[np.ndarray, np.ndarray]:
    """geometry_msgs/WrenchStamped or Wrench -> (force N, torque N*m) as 3-vectors in the
    message's frame (what core.wrist_load takes); ConversionError on a non-finite value."""
    w = getattr(msg, "wrench", msg)
    force = np.array([w.force.x, w.force.y, w.force.z], dtype=float)
    torque = np.array([w.torque.x, w.torque.y, w.torque.z], dtype=float)
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(torque))):
        raise ConversionError(f"invalid wrench: force {force.tolist()}, torque {torque.tolist()} not finite")
    return force, torque


def arrays_to_cloud(points: np.ndarray, colors: np.ndarray | None, frame_id: str, stamp=None):
    """sensor_msgs/PointCloud2 (unorganized, little-endian x y z [rgb] float32, dense when
    finite); colors (N,3) uint8 0..255 or floats 0..1, None for no rgb field."""
    from sensor_msgs.msg import PointCloud2, PointField
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    layout, step = cloud_layout(len(pts), colors is not None)
    msg.fields = [PointField(name=n, offset=o, datatype=t, count=1) for n, o, t in layout]
    msg.height, msg.width = 1, len(pts)
    msg.is_bigendian = False
    msg.point_step, msg.row_step = step, step * len(pts)
    msg.is_dense = bool(np.all(np.isfinite(pts)))
    msg.data = arrays_to_cloud_bytes(pts, colors)
    return msg
