"""The object frame, carried from hand to hand by forward kinematics.

CONVENTIONS.md: T_base_object = T_base_hand(q) * inv(hand_in_object). The frame is fixed
at reset (the first grasp); at a handover the new hand's pose in the object frame comes
from both hands' kinematics at the handover instant; registration then refines it (the
paper: the ICP result "is also used to update the position of observing an object
because there is a risk that objects slightly move in robot hand").
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from regrasp_common.core.robot import ARMS, ARM_JOINTS, HAND_FRAME, HEAD_JOINTS
from regrasp_common.core.robot_model import RobotModel
from regrasp_common.core.transforms import invert, is_rigid


class FrameError(ValueError):
    """A frame, arm or joint state the object frame cannot be computed from."""


class ObjectFrame:
    """Which hand holds the object and where that hand is in the object frame."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.holding_arm: str | None = None
        self.hand_in_object = np.eye(4)

    @property
    def is_set(self) -> bool:
        return self.holding_arm is not None

    def reset(self, holding_arm: str, hand_in_object: np.ndarray | None = None) -> None:
        arm = check_arm(holding_arm)
        H = np.eye(4) if hand_in_object is None else np.asarray(hand_in_object, dtype=float)
        if not is_rigid(H, tol=1e-5):
            raise FrameError("hand_in_object is not a rigid transform (check the quaternion)")
        self.holding_arm, self.hand_in_object = arm, H

    def configuration(self, names: Sequence[str], positions: Sequence[float],
                      required_arms: Sequence[str] = ()) -> np.ndarray:
        """q from a joint state; the holding arm's and head joints must be present (else the
        pose would silently be the neutral one)."""
        missing = [n for arm in required_arms for n in ARM_JOINTS[arm] if n not in names]
        missing += [n for n in HEAD_JOINTS if n not in names]
        if missing:
            raise FrameError("joint state lacks " + ", ".join(missing))
        if not np.all(np.isfinite(np.asarray(positions, dtype=float))):
            raise FrameError("joint state has non-finite positions")
        try:
            return self.robot.configuration(list(names), list(positions))
        except ValueError as exc:
            raise FrameError(str(exc)) from None

    def object_in_base(self, q: np.ndarray) -> np.ndarray:
        """T_base_object = T_base_hand(q) * inv(hand_in_object)."""
        self._require_set()
        return self.robot.hand_pose(q, self.holding_arm) @ invert(self.hand_in_object)

    def frame_in_object(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Pose of any robot frame (e.g. the camera) in the object frame at q."""
        try:
            T_base_frame = self.robot.frame_pose(q, frame)
        except KeyError:
            raise FrameError(f"unknown frame '{frame}' (not in the robot description)") from None
        return invert(self.object_in_base(q)) @ T_base_frame

    def handover(self, q: np.ndarray, new_arm: str) -> np.ndarray:
        """New hand in the object frame from both hands' kinematics at the handover posture."""
        self._require_set()
        new_arm = check_arm(new_arm)
        H_new = invert(self.object_in_base(q)) @ self.robot.hand_pose(q, new_arm)
        self.holding_arm, self.hand_in_object = new_arm, H_new
        return H_new

    def correct(self, delta_in_object: np.ndarray) -> None:
        """Apply a registration correction: the points moved by delta, so the hand did too."""
        self.hand_in_object = delta_in_object @ self.hand_in_object

    def _require_set(self) -> None:
        if not self.is_set:
            raise FrameError("object frame not set: call reset first")


def check_arm(arm: str) -> str:
    a = (arm or "").strip().lower()
    if a not in ARMS:
        raise FrameError(f"unknown arm '{arm}' (use 'left' or 'right')")
    return a


__all__ = ["ObjectFrame", "FrameError", "check_arm", "HAND_FRAME"]
