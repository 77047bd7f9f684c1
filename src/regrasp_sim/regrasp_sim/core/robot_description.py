"""The one robot description: TALOS (full_v2) from the example-robot-data package.

The sim publishes this URDF string on /robot_description; every other node builds
its kinematic model from that string, never from a file of its own.  Legs and
torso are locked (fixed joints) because the paper's task only uses arms + head.
"""
from __future__ import annotations

import functools
import os
import re
import sysconfig
from pathlib import Path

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
# Locked joints (fixed in the published URDF).
LOCKED_JOINT_PATTERN = re.compile(r"^(leg_(left|right)_\d_joint|torso_[12]_joint)$")
# Gripper joint range (rad).  Measured on the fingertip collision meshes: at 0 the pads
# are 92 mm apart (open); toward -0.96 they close (the single finger passes between the
# two double fingers, so closing on nothing ends near -0.96).
GRIPPER_OPEN = 0.0
GRIPPER_CLOSED = -0.959931088597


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


def mimic_joints(urdf: str) -> dict[str, tuple[str, float, float]]:
    """name -> (mimicked joint, multiplier, offset) for every mimic joint."""
    out = {}
    for m in re.finditer(r'<joint name="([^"]+)"[^>]*>(.*?)</joint>', urdf, re.S):
        mm = re.search(r'<mimic joint="([^"]+)"(?: multiplier="([^"]+)")?(?: offset="([^"]+)")?', m.group(2))
        if mm:
            out[m.group(1)] = (mm.group(1), float(mm.group(2) or 1.0), float(mm.group(3) or 0.0))
    return out
