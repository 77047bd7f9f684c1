"""Pinocchio model of the robot, built from the URDF string on /robot_description.

Mimic finger joints are locked (their motion does not matter for hand poses), so
the reduced model's configuration holds the 14 arm joints, the head and the two
gripper joints only.  Every node that needs kinematics builds it from /robot_description.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pinocchio as pin

from .robot import CAMERA_FRAME, HAND_FRAME, mimic_joints


class RobotModel:
    """Forward kinematics by joint name; the configuration vector is hidden."""

    def __init__(self, urdf: str):
        if not urdf or "<robot" not in urdf:
            raise ValueError("robot description is empty or not a URDF")
        full = pin.buildModelFromXML(urdf)
        self.mimic = mimic_joints(urdf)
        lock = [n for n in self.mimic if full.existJointName(n)]
        lock_ids = [full.getJointId(n) for n in lock]
        self.model = pin.buildReducedModel(full, lock_ids, pin.neutral(full)) if lock_ids else full
        self.data = self.model.createData()
        self.urdf = urdf
        self.joint_names = [n for n in self.model.names[1:]]
        self._q_index = {n: self.model.joints[self.model.getJointId(n)].idx_q for n in self.joint_names}
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        # The full model keeps the mimic finger joints: collision geometry and the
        # gripper model need the real finger placement for a gripper position.
        self.full_model = full
        self.full_data = full.createData()
        self._full_index = self._build_full_index()

    def _build_full_index(self):
        """(full idx_q, reduced idx_q, multiplier, offset) for every full-model joint."""
        rows = []
        for jid in range(1, self.full_model.njoints):
            name = self.full_model.names[jid]
            iq = self.full_model.joints[jid].idx_q
            if self.full_model.joints[jid].nq != 1:
                continue
            if name in self._q_index:
                rows.append((iq, self._q_index[name], 1.0, 0.0))
            elif name in self.mimic and self.mimic[name][0] in self._q_index:
                src, mul, off = self.mimic[name]
                rows.append((iq, self._q_index[src], mul, off))
        arr = np.array(rows, dtype=float).reshape(-1, 4)
        return arr[:, 0].astype(int), arr[:, 1].astype(int), arr[:, 2], arr[:, 3]

    def full_configuration(self, q: np.ndarray) -> np.ndarray:
        """Full-model q (mimic joints follow their source joint) from a reduced q."""
        fi, ri, mul, off = self._full_index
        qf = pin.neutral(self.full_model)
        qf[fi] = mul * np.asarray(q)[ri] + off
        return qf

    # -- configurations -------------------------------------------------------------
    def neutral(self) -> np.ndarray:
        return pin.neutral(self.model)

    def q_index(self, joint: str) -> int:
        try:
            return self._q_index[joint]
        except KeyError:
            raise KeyError(f"unknown joint '{joint}'") from None

    def configuration(self, names: Sequence[str], positions: Sequence[float],
                      base: np.ndarray | None = None, strict: bool = False) -> np.ndarray:
        """q from a JointState-like (names, positions); unknown names are skipped
        unless strict."""
        q = self.neutral() if base is None else np.array(base, dtype=float)
        if len(names) != len(positions):
            raise ValueError(f"{len(names)} joint names but {len(positions)} positions")
        for n, p in zip(names, positions):
            i = self._q_index.get(n)
            if i is None:
                if strict:
                    raise KeyError(f"unknown joint '{n}'")
                continue
            q[i] = float(p)
        return q

    def positions(self, q: np.ndarray, names: Sequence[str]) -> list[float]:
        return [float(q[self.q_index(n)]) for n in names]

    # -- kinematics -----------------------------------------------------------------
    def frame_id(self, frame: str) -> int:
        fid = self.model.getFrameId(frame)
        if fid >= self.model.nframes:
            raise KeyError(f"unknown frame '{frame}'")
        return fid

    def frame_pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        """4x4 pose of a frame in the model's root (base_link) frame."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame_id(frame)].homogeneous.copy()

    def frame_poses(self, q: np.ndarray, frames: Sequence[str]) -> dict[str, np.ndarray]:
        pin.framesForwardKinematics(self.model, self.data, q)
        return {f: self.data.oMf[self.frame_id(f)].homogeneous.copy() for f in frames}

    def hand_pose(self, q: np.ndarray, arm: str) -> np.ndarray:
        return self.frame_pose(q, HAND_FRAME[arm])

    def camera_pose(self, q: np.ndarray) -> np.ndarray:
        return self.frame_pose(q, CAMERA_FRAME)

    def subtree_mass(self, link: str) -> float:
        """Mass (kg) of a link and of every link the URDF puts below it: the load a force
        sensor between that link and its parent carries when still."""
        full = self.full_model
        fid = full.getFrameId(link, pin.FrameType.BODY)
        if fid >= full.nframes:
            raise KeyError(f"unknown link '{link}'")
        data = full.createData()
        pin.computeSubtreeMasses(full, data)
        start = full.frames[fid].parentFrame
        if start == 0:   # the root link: the whole robot (Pinocchio's total leaves out the universe's)
            return float(data.mass[0] + full.inertias[0].mass)
        children: dict[int, list[int]] = {}
        for i in range(1, full.nframes):
            children.setdefault(full.frames[i].parentFrame, []).append(i)
        # Pinocchio keeps a fixed link's inertia on the FIXED_JOINT frame it hangs from (and
        # merges it into the moving joint that carries it); a moving joint's subtree mass
        # holds its link and everything below.
        total, stack = 0.0, [start]
        while stack:
            i = stack.pop()
            f = full.frames[i]
            if f.type == pin.FrameType.JOINT:
                total += float(data.mass[f.parentJoint])
                continue
            if f.type == pin.FrameType.FIXED_JOINT:
                total += float(f.inertia.mass)
            stack.extend(children.get(i, []))
        return total

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def clipped(self, q) -> np.ndarray:
        """q clipped into the joint limits: encoder bias can put a joint resting at its limit
        just outside it, and targets outside the limits are refused."""
        return np.clip(np.asarray(q, float), self.lower, self.upper)


def pose_from_joint_state(model: RobotModel, names: Sequence[str], positions: Sequence[float],
                          frame: str) -> np.ndarray:
    return model.frame_pose(model.configuration(names, positions), frame)


def as_mapping(names: Sequence[str], positions: Sequence[float]) -> Mapping[str, float]:
    return dict(zip(names, map(float, positions)))
