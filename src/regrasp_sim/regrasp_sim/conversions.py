"""The sim package's only module converting ROS messages <-> numpy.

PointCloud2 packing is written here (sensor_msgs_py is not available as a wheel):
fields x y z rgb, all float32, little endian, rgb = uint32 0x00RRGGBB reinterpreted
as float32 (the PCL/RViz convention).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2, PointField
from std_msgs.msg import Header

from regrasp_interfaces.msg import Grasp

CLOUD_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<f4")])


def time_msg(seconds: float) -> Time:
    sec = int(np.floor(seconds))
    return Time(sec=sec, nanosec=min(int(round((seconds - sec) * 1e9)), 999_999_999))


def header(frame_id: str, seconds: float) -> Header:
    return Header(frame_id=frame_id, stamp=time_msg(seconds))


# -- point clouds ---------------------------------------------------------------------
def pack_rgb(colors: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 -> (N,) float32 carrying 0x00RRGGBB."""
    c = np.asarray(colors, np.uint32)
    return ((c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]).astype(np.uint32).view(np.float32)


def unpack_rgb(rgb: np.ndarray) -> np.ndarray:
    u = np.asarray(rgb, np.float32).view(np.uint32)
    return np.stack([(u >> 16) & 255, (u >> 8) & 255, u & 255], axis=1).astype(np.uint8)


def cloud_to_msg(points: np.ndarray, colors: np.ndarray, frame_id: str, seconds: float) -> PointCloud2:
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    arr = np.empty(len(pts), CLOUD_DTYPE)
    arr["x"], arr["y"], arr["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    arr["rgb"] = pack_rgb(np.asarray(colors).reshape(-1, 3))
    msg = PointCloud2()
    msg.header = header(frame_id, seconds)
    msg.height, msg.width = 1, len(pts)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate(("x", "y", "z", "rgb"))]
    msg.is_bigendian = False
    msg.point_step = CLOUD_DTYPE.itemsize
    msg.row_step = msg.point_step * len(pts)
    msg.is_dense = bool(np.all(np.isfinite(pts)))
    msg.data = arr.tobytes()
    return msg


def msg_to_cloud(msg: PointCloud2) -> tuple[np.ndarray, np.ndarray]:
    """(points (N,3) float32, colors (N,3) uint8) from a cloud with float32 x y z rgb fields."""
    offsets = {f.name: f.offset for f in msg.fields}
    missing = [n for n in ("x", "y", "z", "rgb") if n not in offsets]
    if missing:
        raise ValueError(f"PointCloud2 lacks fields {missing}")
    n = msg.width * msg.height
    dtype = np.dtype({"names": ["x", "y", "z", "rgb"], "formats": ["<f4"] * 4,
                      "offsets": [offsets[k] for k in ("x", "y", "z", "rgb")], "itemsize": msg.point_step})
    arr = np.frombuffer(bytes(msg.data), dtype=dtype, count=n)
    pts = np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float32)
    return pts, unpack_rgb(arr["rgb"])


# -- joints ---------------------------------------------------------------------------
def joint_state_msg(names: Sequence[str], positions, velocities=None, efforts=None,
                    seconds: float = 0.0) -> JointState:
    msg = JointState()
    msg.header = header("", seconds)
    msg.name = list(names)
    msg.position = [float(x) for x in positions]
    msg.velocity = [float(x) for x in velocities] if velocities is not None else []
    msg.effort = [float(x) for x in efforts] if efforts is not None else []
    return msg


def trajectory_from_msg(traj) -> tuple[list[str], list[float], list[list[float]], list[list[float]] | None]:
    """trajectory_msgs/JointTrajectory -> (names, times, positions, velocities or None)."""
    names = list(traj.joint_names)
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in traj.points]
    positions = [list(p.positions) for p in traj.points]
    vel = [list(p.velocities) for p in traj.points]
    velocities = vel if any(len(v) for v in vel) else None
    return names, times, positions, velocities


# -- poses ----------------------------------------------------------------------------
def quat_xyzw_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    q = np.array([w, x, y, z], float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError("quaternion is zero or not finite")
    w, x, y, z = q / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_to_quat_xyzw(R: np.ndarray) -> np.ndarray:
    R = np.asarray(R, float)
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


def pose_to_matrix(pose: Pose) -> np.ndarray:
    T = np.eye(4)
    o = pose.orientation
    T[:3, :3] = quat_xyzw_to_matrix(o.x, o.y, o.z, o.w)
    T[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    if not np.all(np.isfinite(T)):
        raise ValueError("pose has non-finite values")
    return T


def matrix_to_pose(T: np.ndarray) -> Pose:
    q = matrix_to_quat_xyzw(T[:3, :3])
    return Pose(position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def pose_stamped(T: np.ndarray, frame_id: str, seconds: float) -> PoseStamped:
    return PoseStamped(header=header(frame_id, seconds), pose=matrix_to_pose(T))


# -- grasps ---------------------------------------------------------------------------
def grasp_to_msg(arm: str, hand_in_object: np.ndarray, width: float, grasp_id: int = 0,
                 score: float = 0.0) -> Grasp:
    return Grasp(id=int(grasp_id), arm=arm, pose=matrix_to_pose(hand_in_object), width=float(width),
                 score=float(score))


def grasp_from_msg(msg: Grasp) -> tuple[str, np.ndarray, float]:
    """(arm, hand pose in the object frame 4x4, width)."""
    return msg.arm, pose_to_matrix(msg.pose), float(msg.width)


# -- images ---------------------------------------------------------------------------
def rgb_image_msg(rgb: np.ndarray, frame_id: str, seconds: float) -> Image:
    h, w = rgb.shape[:2]
    return Image(header=header(frame_id, seconds), height=h, width=w, encoding="rgb8", is_bigendian=0,
                 step=3 * w, data=np.ascontiguousarray(rgb, np.uint8).tobytes())


def depth_image_msg(depth: np.ndarray, frame_id: str, seconds: float) -> Image:
    """32FC1 in meters, NaN where the sensor returns nothing (REP-118)."""
    h, w = depth.shape
    return Image(header=header(frame_id, seconds), height=h, width=w, encoding="32FC1", is_bigendian=0,
                 step=4 * w, data=np.ascontiguousarray(depth, "<f4").tobytes())


def camera_info_msg(K: np.ndarray, width: int, height: int, frame_id: str, seconds: float) -> CameraInfo:
    msg = CameraInfo(header=header(frame_id, seconds), width=width, height=height, distortion_model="plumb_bob")
    msg.d = [0.0] * 5
    msg.k = [float(x) for x in np.asarray(K).ravel()]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    P = np.zeros((3, 4))
    P[:3, :3] = K
    msg.p = [float(x) for x in P.ravel()]
    return msg
