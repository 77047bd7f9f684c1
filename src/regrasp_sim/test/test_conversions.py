"""Message <-> numpy conversions of the sim package."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sensor_msgs.msg")
from regrasp_sim import conversions as conv  # noqa: E402


def test_point_cloud_round_trip_and_layout():
    rng = np.random.default_rng(0)
    pts = rng.normal(0, 0.3, (1000, 3)).astype(np.float32)
    cols = rng.integers(0, 256, (1000, 3)).astype(np.uint8)
    msg = conv.cloud_to_msg(pts, cols, "rgbd_optical_frame", 12.25)
    assert [f.name for f in msg.fields] == ["x", "y", "z", "rgb"]
    assert all(f.datatype == 7 and f.count == 1 for f in msg.fields)   # FLOAT32
    assert msg.point_step == 16 and msg.row_step == 16000 and msg.width == 1000 and msg.height == 1
    assert msg.is_dense and not msg.is_bigendian and len(msg.data) == 16000
    assert msg.header.frame_id == "rgbd_optical_frame"
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 250_000_000
    p, c = conv.msg_to_cloud(msg)
    np.testing.assert_array_equal(p, pts)
    np.testing.assert_array_equal(c, cols)
    # rgb is 0x00RRGGBB in the float's bits (PCL convention).
    one = conv.cloud_to_msg(np.zeros((1, 3)), np.array([[0x12, 0x34, 0x56]]), "f", 0.0)
    assert np.frombuffer(bytes(one.data)[12:16], "<u4")[0] == 0x123456


def test_empty_cloud():
    msg = conv.cloud_to_msg(np.zeros((0, 3)), np.zeros((0, 3), np.uint8), "f", 0.0)
    p, c = conv.msg_to_cloud(msg)
    assert p.shape == (0, 3) and c.shape == (0, 3)


def test_pose_round_trip():
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(1)
    for _ in range(50):
        T = np.eye(4)
        T[:3, :3] = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        T[:3, 3] = rng.normal(size=3)
        np.testing.assert_allclose(conv.pose_to_matrix(conv.matrix_to_pose(T)), T, atol=1e-12)
    # A 90 degree turn about z, in ROS' (x, y, z, w) order.
    q = conv.matrix_to_quat_xyzw(np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]))
    np.testing.assert_allclose(q, [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)


def test_invalid_pose_is_rejected():
    from geometry_msgs.msg import Pose, Quaternion
    with pytest.raises(ValueError, match="quaternion"):
        conv.pose_to_matrix(Pose(orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)))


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
