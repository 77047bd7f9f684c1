"""conversions: model points of a cloud, grasps (the cloud and pose codec is regrasp_common's)."""
import numpy as np
import pytest

pytest.importorskip("rclpy")    # message types come with the ROS environment (scripts/env.sh)

from regrasp_planner import conversions as cv   # noqa: E402


def test_model_points_drop_non_finite_points():
    """The planner reads a model cloud's points (the codec is regrasp_common's, tested there)
    and drops points without coordinates."""
    from regrasp_common.conversions import arrays_to_cloud
    pts = np.array([[1, 2, 3], [np.nan, 0, 0], [4, 5, 6]], float)
    np.testing.assert_allclose(cv.model_points(arrays_to_cloud(pts, None, "object")), [[1, 2, 3], [4, 5, 6]])
    assert cv.model_points(arrays_to_cloud(np.zeros((0, 3)), None, "object")).shape == (0, 3)


def test_grasp_with_a_zero_quaternion_is_refused():
    from geometry_msgs.msg import Pose, Quaternion
    from regrasp_interfaces.msg import Grasp
    with pytest.raises(ValueError, match="quaternion"):
        cv.grasp_to_held(Grasp(arm="left", width=0.05, pose=Pose(orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=0.0))))


