"""The one robot description: TALOS (full_v2) from the example-robot-data package.

The sim publishes this URDF string on /robot_description; every other node builds
its kinematic model from that string, never from a file of its own.  Legs and
torso are locked (fixed joints) because the paper's task only uses arms + head.

This module also holds the robot's names (joints, frames) and the parsers of the
URDF's mimic tags and the SRDF's disabled collision pairs that every package uses.
"""
from __future__ import annotations

import functools
import os
import re
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

# Gravity (m/s^2) along -z of base_link: the world the sim builds, the wrists weigh in and
# the stability model loads the grasps with.
GRAVITY = 9.81
URDF_RELATIVE = "robots/talos_data/robots/talos_full_v2.urdf"
SRDF_RELATIVE = "robots/talos_data/srdf/talos.srdf"

ARMS = ("left", "right")
ARM_JOINTS = {arm: tuple(f"arm_{arm}_{i}_joint" for i in range(1, 8)) for arm in ARMS}
GRIPPER_JOINT = {arm: f"gripper_{arm}_joint" for arm in ARMS}
HEAD_JOINTS = ("head_1_joint", "head_2_joint")
CAMERA_FRAME = "rgbd_optical_frame"
BASE_FRAME = "base_link"
# Tool frame of each hand: grasp poses are expressed for this frame.
HAND_FRAME = {arm: f"gripper_{arm}_base_link" for arm in ARMS}
# Link of each wrist's 6-axis force/torque sensor: it measures the load of this link and
# everything below it (the hand and what it holds), in this link's frame.
WRIST_FT_FRAME = {arm: f"wrist_{arm}_ft_link" for arm in ARMS}
# Locked joints (fixed in the published URDF).
LOCKED_JOINT_PATTERN = re.compile(r"^(leg_(left|right)_\d_joint|torso_[12]_joint)$")
# Gripper joint range (rad): the URDF's limits of gripper_<arm>_joint (upper = open,
# lower = closed; test_robot.py checks both against the URDF).  At 0 the pads are 92 mm
# apart; closing on nothing ends at the lower limit, where the single finger passes
# between the two double fingers.
GRIPPER_OPEN = 0.0
GRIPPER_CLOSED = -0.959931088597
# Where a free arm waits (joint -> rad; its other arm joints 0): elbow bent, out of the
# way of the held object.  The executive parks the giver there after a handover
# (SessionConfig.rest_postures) and the planner plans the next grasp's views with it there.
PARKED = {"arm_left_2_joint": 0.45, "arm_left_4_joint": -0.6,
          "arm_right_2_joint": -0.45, "arm_right_4_joint": -0.6}


def parked_posture(arm: str) -> list[float]:
    """PARKED as positions of ARM_JOINTS[arm] (rad)."""
    return [PARKED.get(j, 0.0) for j in ARM_JOINTS[arm]]


class RobotDescriptionError(RuntimeError):
    """The robot data package is missing or unreadable."""


def example_robot_data_dir() -> Path:
    """Folder of the installed example-robot-data package (cmeel prefix)."""
    candidates = []
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if env:
        candidates.append(Path(env))
    for key in ("purelib", "platlib"):
        candidates.append(Path(sysconfig.get_paths()[key]) / "cmeel.prefix" / "share" / "example-robot-data")
    candidates.append(Path("/opt/openrobots/share/example-robot-data"))
    for c in candidates:
        if (c / URDF_RELATIVE).is_file():
            return c
    raise RobotDescriptionError(
        "example-robot-data not found (looked in: %s); install it with "
        "'pip install example-robot-data' (scripts/setup.sh does)" % ", ".join(map(str, candidates)))


@functools.lru_cache(maxsize=None)
def talos_urdf(lock_legs_and_torso: bool = True) -> str:
    """URDF string with absolute mesh paths and the legs/torso locked."""
    root = example_robot_data_dir()
    text = (root / URDF_RELATIVE).read_text()
    text = re.sub(r"package://+example-robot-data/+", str(root).rstrip("/") + "/", text)
    if lock_legs_and_torso:
        def lock(m: re.Match) -> str:
            name = m.group(1)
            if LOCKED_JOINT_PATTERN.match(name):
                return f'<joint name="{name}" type="fixed"'
            return m.group(0)
        text = re.sub(r'<joint name="([^"]+)" type="[^"]+"', lock, text)
    return text


def with_file_uris(urdf: str) -> str:
    """The URDF with its absolute mesh paths as file:// URIs, as /robot_description carries
    them: RViz and other URDF readers resolve URIs (package:// or file://), not bare paths."""
    return re.sub(r'filename="/', 'filename="file:///', urdf)


@functools.lru_cache(maxsize=None)
def talos_srdf() -> str:
    """SRDF string (disabled collision pairs)."""
    return (example_robot_data_dir() / SRDF_RELATIVE).read_text()


def _parse(xml: str, what: str) -> ET.Element:
    try:
        return ET.fromstring(xml)
    except ET.ParseError as e:
        raise ValueError(f"{what} is not well-formed XML: {e}") from None


def mimic_joints(urdf: str) -> dict[str, tuple[str, float, float]]:
    """name -> (mimicked joint, multiplier, offset) for every joint with a <mimic> tag."""
    out = {}
    for j in _parse(urdf, "robot description").iter("joint"):
        m = j.find("mimic")
        if m is not None:
            out[j.get("name")] = (m.get("joint"), float(m.get("multiplier", 1.0)), float(m.get("offset", 0.0)))
    return out


def joint_limits(urdf: str, joint: str) -> tuple[float, float]:
    """(lower, upper) position limits of a joint of the URDF."""
    for j in _parse(urdf, "robot description").iter("joint"):
        if j.get("name") == joint:
            lim = j.find("limit")
            if lim is None:
                raise ValueError(f"joint '{joint}' has no <limit>")
            return float(lim.get("lower", 0.0)), float(lim.get("upper", 0.0))
    raise KeyError(f"unknown joint '{joint}'")


def origin_matrix(element) -> np.ndarray:
    """4x4 of a URDF element's <origin xyz rpy> (identity without one); rpy are fixed-axis
    roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)), as the URDF specification says."""
    T = np.eye(4)
    o = element.find("origin") if element is not None else None
    if o is not None:
        T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in o.get("rpy", "0 0 0").split()]).as_matrix()
        T[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
    return T


def mesh_path(filename: str) -> str:
    """Local path of a URDF mesh reference: a file:// URI (what /robot_description carries)
    or a plain path."""
    return filename[len("file://"):] if filename.startswith("file://") else filename


def disabled_collision_pairs(srdf: str | None) -> list[tuple[str, str]]:
    """(link1, link2) of every <disable_collisions> of an SRDF (none for an empty one)."""
    if not srdf:
        return []
    return [(e.get("link1"), e.get("link2")) for e in _parse(srdf, "semantic description").iter("disable_collisions")
            if e.get("link1") and e.get("link2")]
