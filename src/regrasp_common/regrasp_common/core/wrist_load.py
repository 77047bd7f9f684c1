"""The held object's mass, weighed by a wrist force/torque sensor (as a real TALOS can).

Static: the arm must be still (the planner asks while the robot waits), so that the wrist
carries weights only -- the hand's and the object's. An accelerating arm adds inertial
forces no single reading tells from weight; `WristLoad.across` shows them.

Sensor convention (MuJoCo's force sensor, and a wrist sensor's): the force the arm
exerts on the sensor link, in that link's frame. Holding still, it points up and is the
weight of the sensor link and everything below it, which is what `RobotModel.subtree_mass`
of the link gives for the empty hand.
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from .robot import ARM_JOINTS, ARMS, GRAVITY as G, WRIST_FT_FRAME
from .robot_model import RobotModel
from .transforms import homogeneous, is_rigid

GRAVITY = (0.0, 0.0, -G)   # m/s^2 in base_link


class WristLoadError(ValueError):
    """The input cannot give a mass; the message says why."""


@dataclasses.dataclass(frozen=True)
class WristLoad:
    mass: float        # kg, the held object: about 0 for an empty hand (noise can make it negative)
    hand_mass: float   # kg, what the sensor carries without an object (subtracted)
    across: float      # N, the measured force across gravity: about 0 when still


def _vector(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise WristLoadError(f"{what} must be 3 numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise WristLoadError(f"{what} {a.tolist()} is not finite")
    return a


def load_from_wrench(force, torque, sensor_rotation, hand_mass: float, gravity=GRAVITY) -> WristLoad:
    """The held mass from one wrench (force N, torque N*m, sensor frame), the sensor link's
    orientation in the world (3x3) and the mass the sensor carries empty (kg).

    The torque is not needed for the mass, but it is half of the same reading: a
    non-finite one means the sample is broken."""
    f = _vector(force, "wrist force")
    _vector(torque, "wrist torque")
    R = np.asarray(sensor_rotation, dtype=float)
    if R.shape != (3, 3) or not is_rigid(homogeneous(R, np.zeros(3))):
        raise WristLoadError("sensor orientation is not a finite 3x3 rotation")
    if not np.isfinite(hand_mass) or hand_mass < 0:
        raise WristLoadError(f"hand mass {hand_mass} is not a finite mass")
    g = _vector(gravity, "gravity")
    g_norm = float(np.linalg.norm(g))
    if g_norm == 0.0:
        raise WristLoadError("gravity is zero: nothing to weigh with")
    up = -g / g_norm
    support = R @ f                      # world frame
    lift = float(support @ up)
    return WristLoad(mass=lift / g_norm - float(hand_mass), hand_mass=float(hand_mass),
                     across=float(np.linalg.norm(support - lift * up)))


class WristLoadModel:
    """Held mass from the measured joint state and one wrist's wrench, on the robot model
    built from /robot_description (sensor orientation by forward kinematics, the hand's mass
    from the URDF's inertials)."""

    def __init__(self, robot: RobotModel, gravity=GRAVITY):
        self.robot = robot
        self.gravity = _vector(gravity, "gravity")
        self.hand_mass = {arm: robot.subtree_mass(WRIST_FT_FRAME[arm]) for arm in ARMS}

    def load(self, arm: str, names: Sequence[str], positions: Sequence[float], force, torque) -> WristLoad:
        """`names`, `positions`: a joint state with at least the arm's joints (rad)."""
        if arm not in ARMS:
            raise WristLoadError(f"unknown arm '{arm}': use 'left' or 'right'")
        if len(names) != len(positions):
            raise WristLoadError(f"{len(names)} joint names but {len(positions)} positions")
        missing = [j for j in ARM_JOINTS[arm] if j not in names]
        if missing:
            raise WristLoadError(f"the joint state lacks the {arm} arm's {', '.join(missing)}: "
                                 "the sensor's orientation is unknown")
        by_name = dict(zip(names, positions))
        if not np.all(np.isfinite([float(by_name[j]) for j in ARM_JOINTS[arm]])):
            raise WristLoadError(f"the {arm} arm's joint positions are not finite")
        q = self.robot.configuration(names, positions)
        R = self.robot.frame_pose(q, WRIST_FT_FRAME[arm])[:3, :3]
        return load_from_wrench(force, torque, R, self.hand_mass[arm], self.gravity)

    def median_mass(self, arm: str, names: Sequence[str], positions: Sequence[float], readings) -> float:
        """The held mass (kg) as the median over `readings` ((force, torque) pairs) at one
        joint state: a single reading's noise is a few tens of grams."""
        if not readings:
            raise WristLoadError(f"no {arm} wrist readings to weigh with")
        return float(np.median([self.load(arm, names, positions, f, t).mass for f, t in readings]))
