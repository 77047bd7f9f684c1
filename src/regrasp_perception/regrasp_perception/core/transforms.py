"""Rigid transforms as 4x4 matrices (the one representation used by the core).

Poses cross the ROS boundary as (position, quaternion x y z w); everything inside the
core is a homogeneous matrix so that frame chains read like the math in CONVENTIONS.md.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def pose_to_matrix(position, quaternion_xyzw) -> np.ndarray:
    """4x4 from a translation and a unit quaternion (x, y, z, w); rejects a zero quaternion."""
    q = np.asarray(quaternion_xyzw, dtype=float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError("quaternion is zero or not finite")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(q / n).as_matrix()
    T[:3, 3] = np.asarray(position, dtype=float)
    return T


def matrix_to_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position, quaternion x y z w) of a 4x4."""
    return T[:3, 3].copy(), Rotation.from_matrix(T[:3, :3]).as_quat()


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
    """Rotation angle of T (rad, 0..pi)."""
    c = (np.trace(T[:3, :3]) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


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
