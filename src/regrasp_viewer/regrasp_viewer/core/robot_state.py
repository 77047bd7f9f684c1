"""Link transforms of the robot from its URDF and a joint state (ROS-free).

What robot_state_publisher does, with the project's Pinocchio model (regrasp_common's
RobotModel, the one every node builds from /robot_description): every URDF joint becomes one transform
parent link -> child link. Fixed joints (the URDF's own and the legs/torso the published
description locks) never change: they go on /tf_static once; the others (revolute,
continuous, prismatic, mimic finger joints included) are computed per joint state.
"""
from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from typing import Sequence

import numpy as np
import pinocchio as pin
from regrasp_common.core.robot_model import RobotModel


MOVING_TYPES = ("revolute", "continuous", "prismatic")


@dataclasses.dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str
    parent: str
    child: str


def urdf_joints(urdf: str) -> list[UrdfJoint]:
    root = ET.fromstring(urdf)
    out = []
    for j in root.findall("joint"):
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None:
            raise ValueError(f"URDF joint '{j.get('name')}' lacks a parent or child link")
        out.append(UrdfJoint(j.get("name"), j.get("type", ""), p.get("link"), c.get("link")))
    return out


def urdf_links(urdf: str) -> list[str]:
    return [link.get("name") for link in ET.fromstring(urdf).findall("link")]


class RobotState:
    """Per-joint transforms (parent link -> child link, 4x4) at a joint state."""

    def __init__(self, urdf: str):
        self.robot = RobotModel(urdf)
        self.joints = urdf_joints(urdf)
        self.links = urdf_links(urdf)
        unsupported = [j.name for j in self.joints if j.kind not in MOVING_TYPES + ("fixed",)]
        if unsupported:
            raise ValueError(f"joint types other than fixed/revolute/continuous/prismatic: {unsupported}")
        m = self.robot.full_model
        self._fid = {}
        for link in self.links:
            fid = m.getFrameId(link, pin.FrameType.BODY)
            if fid >= m.nframes:
                raise ValueError(f"link '{link}' is not in the kinematic model")
            self._fid[link] = fid
        self.fixed = [j for j in self.joints if j.kind == "fixed"]
        self.moving = [j for j in self.joints if j.kind in MOVING_TYPES]
        children = {j.child for j in self.joints}
        self.roots = [link for link in self.links if link not in children]

    def _link_poses(self, names: Sequence[str], positions: Sequence[float]) -> dict:
        q = self.robot.configuration(list(names), list(positions))
        m, d = self.robot.full_model, self.robot.full_data
        pin.framesForwardKinematics(m, d, self.robot.full_configuration(q))
        return d

    def _relative(self, d, joints) -> list[tuple[str, str, np.ndarray]]:
        out = []
        for j in joints:
            T = d.oMf[self._fid[j.parent]].actInv(d.oMf[self._fid[j.child]])
            out.append((j.parent, j.child, T.homogeneous.copy()))
        return out

    def static_transforms(self) -> list[tuple[str, str, np.ndarray]]:
        """Fixed joints: the same at every configuration."""
        return self._relative(self._link_poses([], []), self.fixed)

    def moving_transforms(self, names: Sequence[str], positions: Sequence[float]) -> list[tuple[str, str, np.ndarray]]:
        """Moving joints at a joint state (joints it does not name stay at 0; names the
        robot does not know are ignored, like robot_state_publisher)."""
        if len(names) != len(positions):
            raise ValueError(f"joint state has {len(names)} names but {len(positions)} positions")
        if not np.all(np.isfinite(np.asarray(positions, float))):
            raise ValueError("joint state has non-finite positions")
        return self._relative(self._link_poses(names, positions), self.moving)

    def link_poses(self, names: Sequence[str], positions: Sequence[float]) -> dict[str, np.ndarray]:
        """Every link's pose in the root frame at a joint state (same checks as above)."""
        if len(names) != len(positions):
            raise ValueError(f"joint state has {len(names)} names but {len(positions)} positions")
        if not np.all(np.isfinite(np.asarray(positions, float))):
            raise ValueError("joint state has non-finite positions")
        d = self._link_poses(names, positions)
        return {link: d.oMf[fid].homogeneous.copy() for link, fid in self._fid.items()}


def compose(transforms: dict[str, tuple[str, np.ndarray]], frame: str, root: str) -> np.ndarray:
    """Pose of `frame` in `root` from child -> (parent, T_parent_child) edges (a TF tree)."""
    T = np.eye(4)
    seen = set()
    while frame != root:
        if frame not in transforms or frame in seen:
            raise KeyError(f"no TF path from '{frame}' to '{root}'")
        seen.add(frame)
        parent, T_pc = transforms[frame]
        T = T_pc @ T
        frame = parent
    return T
