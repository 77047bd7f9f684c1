"""Perception's own conversions (the cloud and pose codec is regrasp_common's, tested there)."""
import numpy as np
import pytest

pytest.importorskip("sensor_msgs.msg", reason="needs the ROS message packages (source scripts/env.sh)")
from sensor_msgs.msg import JointState  # noqa: E402

from regrasp_perception import conversions as conv  # noqa: E402


def test_joint_state_arrays():
    js = JointState(name=["a", "b"], position=[1.0, 2.0])
    names, pos = conv.joint_state_arrays(js)
    assert names == ["a", "b"] and pos.tolist() == [1.0, 2.0]
    js.position = [1.0]
    with pytest.raises(conv.ConversionError, match="2 names but 1 positions"):
        conv.joint_state_arrays(js)


def test_object_frame_is_the_inverse_of_the_hand_pose():
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [0.1, 0.2, 0.3]
    from builtin_interfaces.msg import Time
    m = conv.object_frame_msg("gripper_left_base_link", "object", T, Time(sec=3))
    t, r = m.transform.translation, m.transform.rotation
    from regrasp_common.core.transforms import pose_to_matrix
    np.testing.assert_allclose(pose_to_matrix([t.x, t.y, t.z], [r.x, r.y, r.z, r.w]) @ T, np.eye(4), atol=1e-12)
    assert m.header.frame_id == "gripper_left_base_link" and m.child_frame_id == "object"
