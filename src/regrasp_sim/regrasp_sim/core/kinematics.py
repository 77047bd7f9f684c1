"""Small kinematic helpers on the MuJoCo model (sim-internal: placing the arm at reset).

The planner has its own IK on Pinocchio; the sim only needs a presentation posture
(the held object in front of the head camera) and a head look-at, so a damped
least-squares solver on MuJoCo's Jacobians is enough.
"""
from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from regrasp_common.core.transforms import homogeneous


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix."""
    return Rotation.from_matrix(R).as_rotvec()


def mimic_equalities(model: mujoco.MjModel) -> list[tuple[int, int, float, float]]:
    """(follower qpos address, leader qpos address, multiplier, offset) of every joint
    equality: the URDF's mimic finger joints as MuJoCo compiled them."""
    return [(int(model.jnt_qposadr[model.eq_obj1id[e]]), int(model.jnt_qposadr[model.eq_obj2id[e]]),
             float(model.eq_data[e][1]), float(model.eq_data[e][0]))
            for e in range(model.neq) if model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT]


def body_pose(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> np.ndarray:
    return homogeneous(np.asarray(data.xmat[body]).reshape(3, 3), data.xpos[body])


def solve_body_pose(model: mujoco.MjModel, data: mujoco.MjData, body: int, target: np.ndarray,
                    qpos_adr: np.ndarray, dof_adr: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                    point: np.ndarray | None = None, rot_weight: float = 0.3, iters: int = 200,
                    damping: float = 1e-3, tol: float = 1e-5) -> float:
    """Damped least squares on data.qpos[qpos_adr] so that the body frame (or the body-frame
    point `point`) reaches target (4x4). Returns the final pose error norm."""
    point = np.zeros(3) if point is None else np.asarray(point, float)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    err_norm = np.inf
    for _ in range(iters):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        R = data.xmat[body].reshape(3, 3)
        p = data.xpos[body] + R @ point
        e = np.concatenate([target[:3, 3] - p, rot_weight * rotation_log(target[:3, :3] @ R.T)])
        err_norm = float(np.linalg.norm(e))
        if err_norm < tol:
            break
        mujoco.mj_jac(model, data, jacp, jacr, p, body)
        J = np.vstack([jacp[:, dof_adr], rot_weight * jacr[:, dof_adr]])
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), e)
        step = np.max(np.abs(dq))
        if step > 0.3:
            dq *= 0.3 / step
        data.qpos[qpos_adr] = np.clip(data.qpos[qpos_adr] + dq, lower, upper)
    return err_norm
