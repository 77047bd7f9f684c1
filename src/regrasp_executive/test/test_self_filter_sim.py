"""Self filter on sim captures: >= 99 % of the gripper's points go, < 1 % of the object's.

Ground truth (true joints, true object pose and mesh) only labels the points; the filter
itself runs on the measured joint state, as on the robot.  The captures follow the
planner's view tour in the sim, so this test lives with the executive (the package that
may use sim, planner and perception together).
"""
import numpy as np
import pytest

from regrasp_common.core import metrics as ev
from regrasp_common.core.transforms import invert, transform_points
from regrasp_perception.core.model_builder import PerceptionConfig
from regrasp_perception.core.self_filter import RobotBody, SelfFilter


@pytest.fixture(scope="module")
def session():
    from regrasp_executive.benchmarks.sim_views import capture_views
    s = capture_views("box", "left", seed=3, n_views=5)   # sim default noise and encoder bias
    assert len(s.views) >= 4
    return s


def labels(s, body, v):
    p_mesh = transform_points(invert(v.T_base_object_true) @ v.T_base_camera_true, v.points)
    d_obj = ev.point_to_mesh_distance(p_mesh, s.vertices, s.faces)
    p_base = transform_points(v.T_base_camera_true, v.points)
    d_grip = np.abs(body.signed_distance(p_base, v.joint_names, v.true_positions, links=r"gripper_.*"))
    obj = (d_obj < 0.004) & (d_obj < d_grip)
    grip = (d_grip < 0.012) & (d_grip < d_obj)
    return obj, grip


def test_gripper_removed_object_kept(session):
    cfg = PerceptionConfig()
    body = RobotBody(session.urdf)
    sf = SelfFilter(body, cfg.self_filter_padding, cfg.self_filter_contact_padding)
    n_obj = n_grip = rm_obj = rm_grip = 0
    for v in session.views:
        obj, grip = labels(session, body, v)
        removed = sf.robot_mask(transform_points(v.camera_pose_measured, v.points), v.joint_names, v.measured,
                                "left", camera=v.camera_pose_measured[:3, 3])
        n_obj, n_grip = n_obj + obj.sum(), n_grip + grip.sum()
        rm_obj, rm_grip = rm_obj + (removed & obj).sum(), rm_grip + (removed & grip).sum()
    assert n_obj > 5000 and n_grip > 5000          # both really are in view
    assert rm_grip / n_grip >= 0.99, f"only {rm_grip / n_grip:.4f} of the gripper points removed"
    assert rm_obj / n_obj < 0.01, f"{rm_obj / n_obj:.4f} of the object points removed"


def test_measured_joints_really_are_biased(session):
    """The test is not trivially passed with perfect kinematics."""
    v = session.views[0]
    assert np.abs(v.measured - v.true_positions).max() > 5e-4
