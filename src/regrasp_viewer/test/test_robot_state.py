"""RobotState (ROS-free): every URDF link reachable from the root through the published
transforms, which compose to the kinematic model's frame poses; bad joint states refused."""
import numpy as np
import pytest

from regrasp_common.core.robot import CAMERA_FRAME, HAND_FRAME
from regrasp_common.core.robot import talos_urdf, with_file_uris
from regrasp_common.core.robot_model import RobotModel
from regrasp_viewer.core.robot_state import RobotState, compose


@pytest.fixture(scope="module")
def state():
    return RobotState(with_file_uris(talos_urdf()))


def test_every_link_has_a_path_to_the_root_matching_the_kinematics(state):
    robot = RobotModel(state.robot.urdf)
    names = robot.joint_names
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper)
    tree = {c: (p, T) for p, c, T in state.static_transforms() + state.moving_transforms(names, q)}
    assert state.roots == ["base_link"]
    assert set(tree) | {"base_link"} == set(state.links)
    pin_q = robot.configuration(names, q)
    for frame in (HAND_FRAME["left"], HAND_FRAME["right"], CAMERA_FRAME):
        np.testing.assert_allclose(compose(tree, frame, "base_link"), robot.frame_pose(pin_q, frame), atol=1e-9)


def test_fixed_joints_do_not_move_and_moving_ones_do(state):
    names = state.robot.joint_names
    a = {c: T for _, c, T in state.moving_transforms(names, np.zeros(len(names)))}
    b = {c: T for _, c, T in state.moving_transforms(names, np.full(len(names), 0.3))}
    moved = [c for c in a if not np.allclose(a[c], b[c])]
    assert len(moved) == len(state.moving)      # mimic finger joints follow their gripper joint
    assert {j.child for j in state.fixed}.isdisjoint(a)


def test_bad_joint_states_are_refused_by_name(state):
    with pytest.raises(ValueError, match="2 names but 1 positions"):
        state.moving_transforms(["arm_left_1_joint", "arm_left_2_joint"], [0.0])
    with pytest.raises(ValueError, match="non-finite"):
        state.moving_transforms(["arm_left_1_joint"], [float("nan")])
    with pytest.raises(KeyError, match="no TF path"):
        compose({}, "object", "base_link")
