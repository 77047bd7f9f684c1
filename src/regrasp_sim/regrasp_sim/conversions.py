"""The sim package's only module converting ROS messages <-> numpy (poses and
point clouds through the shared codec, regrasp_common.conversions)."""
from __future__ import annotations

from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Vector3, Wrench, WrenchStamped
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header

from regrasp_common.conversions import arrays_to_cloud, matrix_to_pose_msg, pose_msg_to_matrix  # noqa: F401
from regrasp_interfaces.msg import Grasp


def time_msg(seconds: float) -> Time:
    sec = int(np.floor(seconds))
    return Time(sec=sec, nanosec=min(int(round((seconds - sec) * 1e9)), 999_999_999))


def header(frame_id: str, seconds: float) -> Header:
    return Header(frame_id=frame_id, stamp=time_msg(seconds))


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
def pose_stamped(T: np.ndarray, frame_id: str, seconds: float) -> PoseStamped:
    return PoseStamped(header=header(frame_id, seconds), pose=matrix_to_pose_msg(T))


def wrench_stamped_msg(force, torque, frame_id: str, seconds: float) -> WrenchStamped:
    """A wrist F/T reading (N, N*m) in its sensor link's frame (regrasp_common.conversions
    reads it back)."""
    f, t = (Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in (force, torque))
    return WrenchStamped(header=header(frame_id, seconds), wrench=Wrench(force=f, torque=t))


# -- grasps ---------------------------------------------------------------------------
def grasp_to_msg(arm: str, hand_in_object: np.ndarray, width: float, grasp_id: int = 0,
                 score: float = 0.0) -> Grasp:
    return Grasp(id=int(grasp_id), arm=arm, pose=matrix_to_pose_msg(hand_in_object), width=float(width),
                 score=float(score))


def grasp_from_msg(msg: Grasp) -> tuple[str, np.ndarray, float]:
    """(arm, hand pose in the object frame 4x4, width)."""
    return msg.arm, pose_msg_to_matrix(msg.pose), float(msg.width)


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
