"""Message <-> numpy conversions of the sim package."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sensor_msgs.msg")
from regrasp_sim import conversions as conv  # noqa: E402


def test_capture_cloud_layout_and_stamp():
    """The sim's capture cloud: x y z rgb float32, its stamp from the sim clock, uint8 colors
    (the codec itself is regrasp_common's, tested there)."""
    from regrasp_common.conversions import cloud_to_arrays
    rng = np.random.default_rng(0)
    pts = rng.normal(0, 0.3, (1000, 3)).astype(np.float32)
    cols = rng.integers(0, 256, (1000, 3)).astype(np.uint8)
    msg = conv.arrays_to_cloud(pts, cols, "rgbd_optical_frame", conv.time_msg(12.25))
    assert [f.name for f in msg.fields] == ["x", "y", "z", "rgb"]
    assert all(f.datatype == 7 and f.count == 1 for f in msg.fields)   # FLOAT32
    assert msg.point_step == 16 and msg.row_step == 16000 and msg.width == 1000 and msg.height == 1
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 250_000_000
    p, c = cloud_to_arrays(msg)
    np.testing.assert_array_equal(p, pts)
    np.testing.assert_allclose(c * 255.0, cols, atol=1e-9)


def test_invalid_pose_is_rejected():
    from geometry_msgs.msg import Pose, Quaternion
    from regrasp_interfaces.msg import Grasp
    with pytest.raises(ValueError, match="quaternion"):
        conv.grasp_from_msg(Grasp(arm="left", pose=Pose(orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=0.0))))


def test_grasp_and_joint_state_and_trajectory():
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    T = np.eye(4)
    T[:3, 3] = [0.01, 0.02, -0.13]
    arm, back, width = conv.grasp_from_msg(conv.grasp_to_msg("right", T, 0.05, grasp_id=3))
    assert arm == "right" and width == 0.05
    np.testing.assert_allclose(back, T, atol=1e-12)
    js = conv.joint_state_msg(["a", "b"], [1.0, 2.0], [0.1, 0.2], None, 3.5)
    assert js.name == ["a", "b"] and list(js.position) == [1.0, 2.0] and list(js.effort) == []
    traj = JointTrajectory(joint_names=["a"], points=[
        JointTrajectoryPoint(positions=[0.5], time_from_start=Duration(sec=1, nanosec=500_000_000))])
    names, times, pos, vel = conv.trajectory_from_msg(traj)
    assert names == ["a"] and times == [1.5] and pos == [[0.5]] and vel is None


def test_images_and_camera_info():
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[1, 2] = [10, 20, 30]
    msg = conv.rgb_image_msg(rgb, "cam", 1.0)
    assert msg.encoding == "rgb8" and msg.step == 18
    assert np.frombuffer(bytes(msg.data), np.uint8).reshape(4, 6, 3)[1, 2].tolist() == [10, 20, 30]
    depth = np.full((4, 6), np.nan, np.float32)
    depth[0, 0] = 0.5
    d = conv.depth_image_msg(depth, "cam", 1.0)
    assert d.encoding == "32FC1" and np.frombuffer(bytes(d.data), "<f4")[0] == 0.5
    K = np.array([[100.0, 0, 2.5], [0, 100.0, 1.5], [0, 0, 1]])
    info = conv.camera_info_msg(K, 6, 4, "cam", 1.0)
    assert list(info.k) == K.ravel().tolist() and info.p[0] == 100.0 and info.p[3] == 0.0


def test_wrist_wrench_message_frame_stamp_and_values():
    from regrasp_common.conversions import wrench_msg_to_arrays
    msg = conv.wrench_stamped_msg(np.array([0.5, -1.0, 13.9]), np.array([0.01, -0.02, 0.03]), "wrist_left_ft_link",
                                  7.5)
    assert msg.header.frame_id == "wrist_left_ft_link"
    assert msg.header.stamp.sec == 7 and msg.header.stamp.nanosec == 500_000_000
    f, t = wrench_msg_to_arrays(msg)
    np.testing.assert_array_equal(f, [0.5, -1.0, 13.9])
    np.testing.assert_array_equal(t, [0.01, -0.02, 0.03])
