import numpy as np
import pytest

from regrasp_common.core.transforms import quaternion_to_matrix
from regrasp_executive import conversions as conv
from regrasp_executive.core.session import GraspSpec, SessionStats, State


def _random_pose(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(q)
    T[:3, 3] = rng.normal(size=3)
    return T


def test_pose_roundtrip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        T = _random_pose(rng)
        assert np.allclose(conv.pose_msg_to_matrix(conv.matrix_to_pose_msg(T)), T, atol=1e-12)
        R = T[:3, :3]
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)


def test_zero_quaternion_rejected():
    from geometry_msgs.msg import Pose
    from regrasp_interfaces.msg import Grasp
    g = Grasp(arm="left", pose=Pose())
    g.pose.orientation.w = 0.0
    with pytest.raises(ValueError, match="quaternion"):
        conv.grasp_from_msg(g)


def test_grasp_and_status_messages():
    g = GraspSpec(arm="right", pose=_random_pose(np.random.default_rng(1)), width=0.05, score=0.7, id=4)
    back = conv.grasp_from_msg(conv.grasp_to_msg(g))
    assert back.arm == "right" and back.id == 4 and back.width == pytest.approx(0.05)
    assert np.allclose(back.pose, g.pose)
    s = SessionStats(state=State.HANDOVER, regrasps=2, views_captured=9, active_arm="left", detail="x")
    from builtin_interfaces.msg import Time
    m = conv.status_to_msg(s, "sid", 0.5, Time())
    assert m.state == m.STATE_HANDOVER and m.state_name == "HANDOVER" and m.regrasps == 2
    assert m.coverage_estimate == 0.5


def test_hand_in_object_of_add_view():
    from geometry_msgs.msg import Pose
    none = Pose()
    none.orientation.w = 0.0            # what perception sends when no grasp is set
    assert conv.hand_in_object_from_msg(none) is None
    T = np.eye(4)
    T[:3, 3] = [0.01, -0.02, 0.03]
    np.testing.assert_allclose(conv.hand_in_object_from_msg(conv.matrix_to_pose_msg(T)), T, atol=1e-12)


def test_a_handover_plan_keeps_the_selectors_predictions():
    from regrasp_interfaces.msg import HandoverPlan
    msg = HandoverPlan(joint_names=["a"], handover_positions=[1.0], approach_positions=[2.0],
                       retreat_positions=[3.0], expected_gripper_position=-0.4,
                       predicted_update_ratio=0.12, predicted_unseen_fraction=0.16)
    msg.grasp.arm = "right"
    msg.grasp.pose.orientation.w = 1.0
    h = conv.handover_from_msg(msg)
    assert h.predicted_update_ratio == pytest.approx(0.12)
    assert h.predicted_unseen_fraction == pytest.approx(0.16)


def test_rgb_image_rows_with_padding_and_bad_encodings():
    from sensor_msgs.msg import Image
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    padded = np.zeros((2, 12), np.uint8)          # rows padded to 12 bytes (3 past 3 * width)
    padded[:, :9] = rgb.reshape(2, 9)
    msg = Image(height=2, width=3, encoding="rgb8", step=12, data=padded.tobytes())
    assert np.array_equal(conv.rgb_from_image_msg(msg), rgb)
    with pytest.raises(ValueError, match="bgr8"):
        conv.rgb_from_image_msg(Image(height=2, width=3, encoding="bgr8", step=9, data=rgb.tobytes()))
    with pytest.raises(ValueError, match="too short"):
        conv.rgb_from_image_msg(Image(height=2, width=3, encoding="rgb8", step=9, data=rgb.tobytes()[:10]))
