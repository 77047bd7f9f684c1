"""Rigid transforms as 4x4 matrices (the one representation used by every core).

Poses cross the ROS boundary as (position, quaternion x y z w); everything inside the
cores is a homogeneous matrix so that frame chains read like the math in
regrasp_interfaces/CONVENTIONS.md.  Quaternions are (x, y, z, w), as in
geometry_msgs; MuJoCo's (w, x, y, z) is converted with `scalar_first`.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation


def quaternion_to_matrix(quaternion, scalar_first: bool = False) -> np.ndarray:
    """3x3 rotation of a quaternion (x, y, z, w), normalized first.

    A zero or non-finite quaternion has no rotation: ValueError, whatever the caller
    (a message, a bag, a MuJoCo state)."""
    q = np.asarray(quaternion, dtype=float).reshape(-1)
    if q.shape != (4,):
        raise ValueError(f"a quaternion has 4 components, not {q.size}")
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError(f"quaternion {q.tolist()} is zero or not finite")
    return Rotation.from_quat(q / n, scalar_first=scalar_first).as_matrix()


def matrix_to_quaternion(R: np.ndarray, scalar_first: bool = False) -> np.ndarray:
    """Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix (the 3x3 block of a
    4x4 is used).  scipy extracts it by Shepperd's method (the largest of |w|, |x|, |y|,
    |z| first), so it stays exact near 180-degree turns; a slightly non-orthonormal
    matrix gives the quaternion of the nearest rotation."""
    R = np.asarray(R, dtype=float)[:3, :3]
    if not np.all(np.isfinite(R)):
        raise ValueError("rotation matrix has non-finite entries")
    return Rotation.from_matrix(R).as_quat(canonical=True, scalar_first=scalar_first)


def pose_to_matrix(position, quaternion_xyzw) -> np.ndarray:
    """4x4 from a translation and a quaternion (x, y, z, w); ValueError on a zero or
    non-finite quaternion or a non-finite position."""
    p = np.asarray(position, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"position {p.tolist()} is not 3 finite numbers")
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(quaternion_xyzw)
    T[:3, 3] = p
    return T


def matrix_to_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position, quaternion x y z w with w >= 0) of a 4x4."""
    T = np.asarray(T, dtype=float)
    return T[:3, 3].copy(), matrix_to_quaternion(T[:3, :3])


def homogeneous(R: np.ndarray, t) -> np.ndarray:
    """4x4 from a 3x3 rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float).reshape(3, 3)
    T[:3, 3] = np.asarray(t, dtype=float)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (cheaper and exacter than np.linalg.inv)."""
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply T to (N, 3) points."""
    return points @ T[:3, :3].T + T[:3, 3]


def rotate_vectors(T: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    return vectors @ T[:3, :3].T


def from_rotvec_translation(rotvec, translation) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(np.asarray(rotvec, dtype=float)).as_matrix()
    T[:3, 3] = np.asarray(translation, dtype=float)
    return T


def rotation_angle(T: np.ndarray) -> float:
    """Rotation angle of a rotation (3x3) or rigid transform (4x4), rad in 0..pi."""
    c = (np.trace(np.asarray(T, dtype=float)[:3, :3]) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def angle_between(A: np.ndarray, B: np.ndarray) -> float:
    """Angle (rad, 0..pi) of the rotation that turns A's orientation into B's (3x3 or 4x4)."""
    A, B = np.asarray(A, dtype=float)[:3, :3], np.asarray(B, dtype=float)[:3, :3]
    return rotation_angle(A.T @ B)


def translation_norm(T: np.ndarray) -> float:
    return float(np.linalg.norm(T[:3, 3]))


def is_rigid(T: np.ndarray, tol: float = 1e-6) -> bool:
    """True for a finite 4x4 with an orthonormal, right-handed rotation block."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[:3, :3]
    return (np.allclose(R @ R.T, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1.0) < tol
            and np.allclose(T[3], [0, 0, 0, 1], atol=tol))


def fraction_of(T: np.ndarray, fraction: float, about: np.ndarray) -> np.ndarray:
    """The rigid motion that turns by `fraction` of T's rotation and moves the point
    `about` by `fraction` of T's displacement of it (0: identity, 1: T)."""
    c = np.asarray(about, float)
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(fraction * Rotation.from_matrix(T[:3, :3]).as_rotvec()).as_matrix()
    moved = c + fraction * (T[:3, :3] @ c + T[:3, 3] - c)
    out[:3, 3] = moved - out[:3, :3] @ c
    return out


# Solvers and samplers call these thousands of times per planning call on 3- and 6-vectors,
# where numpy's general functions cost more than the arithmetic. They do the same
# operations in the same order (same roundings: results equal numpy's bit for bit).
def vector_norm(x: np.ndarray) -> float:
    """np.linalg.norm of a 1-D float array (numpy computes sqrt(x.dot(x)))."""
    return math.sqrt(x.dot(x))


def cross3(a, b) -> np.ndarray:
    """np.cross of two 3-vectors (numpy's products and differences, on Python floats)."""
    a0, a1, a2 = a.tolist() if isinstance(a, np.ndarray) else a
    b0, b1, b2 = b.tolist() if isinstance(b, np.ndarray) else b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
