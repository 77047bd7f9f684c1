"""Inverse kinematics for the three postures the paper needs (Pinocchio, DLS on log6).

- hand IK: one arm puts its hand frame at a pose (approach/retreat waypoints);
- view IK: the holding arm and the head put the camera on a view direction of the
  held object, looking at its center from >= 0.5 m (Sec. III-A);
- handover IK: both hands on the object at once, their relative pose fixed by the
  two grasps, the object center in front of the robot (Sec. IV, edges).

All three share one damped-least-squares loop: the error is log6 of the pose
error in the moving frame, the step is capped (0.5 rad), joints are clipped to
their limits, and failures restart from seeded random configurations. Free
quantities (camera roll and distance, object orientation) are handled by
re-projecting the target onto the constraint set at every iteration, so the
solver never fights over them.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np
import pinocchio as pin

from .robot import ARM_JOINTS, CAMERA_FRAME, HAND_FRAME, HEAD_JOINTS
from .robot_model import RobotModel
from .transforms import cross3, vector_norm

LOCAL = pin.ReferenceFrame.LOCAL
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclasses.dataclass
class IKResult:
    success: bool
    q: np.ndarray
    error: float            # final weighted error norm
    iterations: int
    restarts: int


def _se3(T: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


class Kinematics:
    """IK solvers on a RobotModel; every solve is deterministic for a given seed."""

    def __init__(self, robot: RobotModel, step_cap: float = 0.5, damping: float = 1e-3,
                 max_iterations: int = 80, restarts: int = 10, pos_tol: float = 1e-3,
                 rot_tol: float = 1e-2):
        self.robot = robot
        self.model, self.data = robot.model, robot.model.createData()
        self.step_cap, self.damping = step_cap, damping
        self.max_iterations, self.restarts = max_iterations, restarts
        self.pos_tol, self.rot_tol = pos_tol, rot_tol
        self.arm_q = {a: np.array([robot.q_index(j) for j in ARM_JOINTS[a]]) for a in ARM_JOINTS}
        self.arm_v = {a: np.array([self.model.joints[self.model.getJointId(j)].idx_v for j in ARM_JOINTS[a]])
                      for a in ARM_JOINTS}
        self.head_q = np.array([robot.q_index(j) for j in HEAD_JOINTS])
        self.head_v = np.array([self.model.joints[self.model.getJointId(j)].idx_v for j in HEAD_JOINTS])
        self.hand_fid = {a: robot.frame_id(HAND_FRAME[a]) for a in HAND_FRAME}
        self.cam_fid = robot.frame_id(CAMERA_FRAME)
        self.lower, self.upper = robot.lower, robot.upper

    # -- helpers ----------------------------------------------------------------------
    def _jacobians(self, q, fids, ref=LOCAL):
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return [pin.getFrameJacobian(self.model, self.data, f, ref) for f in fids]

    def shoulder_reach(self, arm: str) -> tuple[np.ndarray, float]:
        """Shoulder position and the arm's reach (from the model, for quick rejects)."""
        q = self.robot.neutral()
        pin.framesForwardKinematics(self.model, self.data, q)
        j1 = self.model.getJointId(ARM_JOINTS[arm][0])
        sh = self.data.oMi[j1].translation.copy()
        hand = self.data.oMf[self.hand_fid[arm]].translation
        return sh, float(np.linalg.norm(hand - sh)) + 0.2  # + fingers

    def _solve(self, q0: np.ndarray, qi: np.ndarray, vi: np.ndarray,
               residual: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, bool]],
               rng: np.random.Generator, restarts: int | None, max_iterations: int | None,
               seeds: list[np.ndarray] = ()) -> IKResult:
        """Generic DLS: residual(q) -> (error e, Jacobian J over vi, converged)."""
        restarts = self.restarts if restarts is None else restarts
        max_it = self.max_iterations if max_iterations is None else max_iterations
        lo, hi = self.lower[qi], self.upper[qi]
        best = None
        total = 0
        eye = None
        # The iterates depend on the start alone: an attempt from a start that already failed
        # fails the same way (view IK with no solved neighbour gets q0 as a seed too), and
        # only its iterations are counted.
        failed: dict[bytes, int] = {}
        starts = [np.array(q0, float)] + [np.array(s, float) for s in seeds]
        for attempt in range(restarts + 1):
            if attempt < len(starts):
                q = starts[attempt].copy()
            else:
                q = np.array(q0, float)
                q[qi] = rng.uniform(lo, hi)
            q[qi] = np.clip(q[qi], lo, hi)
            start, before = q.tobytes(), total
            if start in failed:
                total += failed[start]
                continue
            prev = np.inf
            stall = 0
            for it in range(max_it):
                e, J, ok = residual(q)
                total += 1
                n = vector_norm(e)
                if ok:
                    return IKResult(True, q, n, total, attempt)
                if best is None or n < best[0]:
                    best = (n, q.copy())
                JJt = J @ J.T
                lam = self.damping + 1e-2 * min(n, 1.0) ** 2
                eye = np.eye(len(e)) if eye is None else eye
                dq = J.T @ np.linalg.solve(JJt + lam * eye, e)
                m = np.abs(dq).max()
                if m > self.step_cap:
                    dq *= self.step_cap / m
                q[qi] = np.clip(q.take(qi) + dq, lo, hi)
                # Early exit: a clear stall (limits or singularity) will not converge.
                if n > 0.98 * prev:
                    stall += 1
                    if stall > 8:
                        break
                else:
                    stall = 0
                prev = n
            failed[start] = total - before
        return IKResult(False, best[1] if best else np.array(q0, float), best[0] if best else np.inf, total,
                        restarts)

    # -- hand IK -------------------------------------------------------------------------
    def hand_ik(self, arm: str, target: np.ndarray, q0: np.ndarray, seed: int = 0,
                restarts: int | None = None, max_iterations: int | None = None,
                seeds: list[np.ndarray] = ()) -> IKResult:
        """Arm joints putting the hand frame at `target` (4x4, base frame)."""
        fid, qi, vi = self.hand_fid[arm], self.arm_q[arm], self.arm_v[arm]
        oMdes = _se3(target)

        def residual(q):
            J = self._jacobians(q, [fid])[0].take(vi, axis=1)
            iMd = self.data.oMf[fid].actInv(oMdes)
            e = pin.log6(iMd).vector
            ok = vector_norm(e[:3]) < self.pos_tol and vector_norm(e[3:]) < self.rot_tol
            return e, pin.Jlog6(iMd) @ J, ok

        return self._solve(q0, qi, vi, residual, np.random.default_rng(seed), restarts, max_iterations, seeds)

    # -- view IK --------------------------------------------------------------------------
    def view_ik(self, arm: str, hand_in_object: np.ndarray, center: np.ndarray, direction: np.ndarray,
                q0: np.ndarray, min_distance: float = 0.5, max_distance: float = 0.9, seed: int = 0,
                restarts: int | None = None, max_iterations: int | None = None,
                seeds: list[np.ndarray] = (), lateral_tol: float = 0.005,
                angle_tol: float = 0.03) -> IKResult:
        """Holding arm + head so that the camera sits on `direction` (object frame) from
        `center`, optical axis through the center, distance within [min, max]."""
        fid_h, fid_c = self.hand_fid[arm], self.cam_fid
        qi = np.concatenate([self.arm_q[arm], self.head_q])
        vi_arm, vi_head = self.arm_v[arm], self.head_v
        v = np.asarray(direction, float) / np.linalg.norm(direction)
        c = np.asarray(center, float)
        G = _se3(hand_in_object)
        z_des = -v
        cos_tol = np.cos(angle_tol)
        n_arm = len(vi_arm)
        Rd = np.empty((3, 3))
        Rd[:, 2] = z_des

        def residual(q):
            Jh, Jc = self._jacobians(q, [fid_h, fid_c])
            oMh, oMc = self.data.oMf[fid_h], self.data.oMf[fid_c]
            hMc = oMh.actInv(oMc)
            T = G * hMc                      # camera in the object frame
            p, R = T.translation, T.rotation
            d = float((p - c) @ v)
            lateral = (p - c) - d * v
            d_des = min(max(d, min_distance), max_distance)
            x = R[:, 0] - (R[:, 0] @ z_des) * z_des
            if vector_norm(x) < 1e-6:
                x = cross3(z_des, [1.0, 0, 0]) if abs(z_des[0]) < 0.9 else cross3(z_des, [0, 1.0, 0])
            x /= vector_norm(x)
            Rd[:, 0], Rd[:, 1] = x, cross3(z_des, x)
            Td = pin.SE3(Rd, c + d_des * v)
            iMd = T.actInv(Td)
            e = pin.log6(iMd).vector
            # Camera velocity relative to the hand, in the camera frame.
            Ad = hMc.inverse().action
            J = np.empty((6, n_arm + len(vi_head)))
            J[:, :n_arm], J[:, n_arm:] = -(Ad @ Jh.take(vi_arm, axis=1)), Jc.take(vi_head, axis=1)
            ok = (vector_norm(lateral) < lateral_tol and float(R[:, 2] @ z_des) > cos_tol
                  and min_distance - 1e-3 <= d <= max_distance + 1e-3)
            return e, pin.Jlog6(iMd) @ J, ok

        return self._solve(q0, qi, None, residual, np.random.default_rng(seed), restarts, max_iterations, seeds)

    def camera_in_object(self, q: np.ndarray, arm: str, hand_in_object: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, q)
        hMc = self.data.oMf[self.hand_fid[arm]].actInv(self.data.oMf[self.cam_fid])
        return (_se3(hand_in_object) * hMc).homogeneous

    # -- handover IK ------------------------------------------------------------------------
    def handover_ik(self, grasp_left: np.ndarray, grasp_right: np.ndarray, center: np.ndarray,
                    q0: np.ndarray, target_center: np.ndarray, center_tol: float = 0.08,
                    center_weight: float = 0.3, seed: int = 0, restarts: int | None = None,
                    max_iterations: int | None = None, seeds: list[np.ndarray] = ()) -> IKResult:
        """Both arms: hands at G_left, G_right on one object (object frame), object center
        (object frame) within center_tol of target_center (base frame)."""
        fl, fr = self.hand_fid["left"], self.hand_fid["right"]
        qi = np.concatenate([self.arm_q["left"], self.arm_q["right"]])
        vl, vr = self.arm_v["left"], self.arm_v["right"]
        GL, GR = _se3(grasp_left), _se3(grasp_right)
        lMr_des = GL.actInv(GR)
        c_in_l = GL.actInv(np.asarray(center, float))   # object center in the left hand frame
        pc = np.asarray(target_center, float)

        def residual(q):
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            Jl = pin.getFrameJacobian(self.model, self.data, fl, LOCAL)
            Jr = pin.getFrameJacobian(self.model, self.data, fr, LOCAL)
            oMl, oMr = self.data.oMf[fl], self.data.oMf[fr]
            lMr = oMl.actInv(oMr)
            iMd = lMr.actInv(lMr_des)
            e1 = pin.log6(iMd).vector
            Ad = lMr.inverse().action
            J1 = np.hstack([-(Ad @ Jl[:, vl]), Jr[:, vr]])
            J1 = pin.Jlog6(iMd) @ J1
            # Object center (fixed in the left hand) towards the front target.
            p = oMl.act(c_in_l)
            Rl = oMl.rotation
            Jl_lin = Rl @ Jl[:3, vl] - _skew(p - oMl.translation) @ (Rl @ Jl[3:, vl])
            e2 = pc - p
            dist = np.linalg.norm(e2)
            if dist > center_tol * 0.5:
                e2w = center_weight * e2
            else:
                e2w = np.zeros(3)
            J2 = center_weight * np.hstack([Jl_lin, np.zeros((3, len(vr)))])
            ok = (np.linalg.norm(e1[:3]) < self.pos_tol and np.linalg.norm(e1[3:]) < self.rot_tol
                  and dist < center_tol)
            return np.concatenate([e1, e2w]), np.vstack([J1, J2]), ok

        return self._solve(q0, qi, None, residual, np.random.default_rng(seed), restarts, max_iterations, seeds)
