"""conversions: PointCloud2 x y z rgb packing, poses, graph message."""
import numpy as np
import pytest

pytest.importorskip("rclpy")    # message types come with the ROS environment (scripts/env.sh)

from regrasp_planner import conversions as cv   # noqa: E402


def test_cloud_roundtrip_with_colors():
    rng = np.random.default_rng(0)
    xyz = rng.normal(size=(500, 3))
    rgb = rng.integers(0, 256, (500, 3)).astype(np.uint8)
    msg = cv.numpy_to_cloud(xyz, rgb, frame_id="object")
    assert [f.name for f in msg.fields] == ["x", "y", "z", "rgb"] and msg.point_step == 16
    back, col = cv.cloud_to_numpy(msg)
    np.testing.assert_allclose(back, xyz.astype(np.float32), atol=0)
    np.testing.assert_array_equal(col, rgb)
    # rgb is the float32 whose bits are 0x00RRGGBB (PCL/RViz convention).
    packed = np.frombuffer(bytes(msg.data), dtype=np.uint32).reshape(-1, 4)[:, 3]
    assert packed[0] == (int(rgb[0, 0]) << 16) | (int(rgb[0, 1]) << 8) | int(rgb[0, 2])


def test_cloud_with_padding_nan_and_big_endian():
    from sensor_msgs.msg import PointCloud2, PointField
    pts = np.array([[1, 2, 3], [np.nan, 0, 0], [4, 5, 6]], np.float32)
    dt = np.dtype({"names": ["x", "y", "z"], "formats": [">f4"] * 3, "offsets": [0, 4, 8], "itemsize": 20})
    arr = np.zeros(3, dt)
    arr["x"], arr["y"], arr["z"] = pts.T
    msg = PointCloud2(height=1, width=3, is_bigendian=True, point_step=20, row_step=60,
                      fields=[PointField(name=k, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                              for i, k in enumerate("xyz")], data=arr.tobytes())
    xyz, rgb = cv.cloud_to_numpy(msg)
    np.testing.assert_allclose(xyz, [[1, 2, 3], [4, 5, 6]])
    assert rgb is None
    assert cv.cloud_to_numpy(cv.numpy_to_cloud(np.zeros((0, 3))))[0].shape == (0, 3)


def test_pose_roundtrip_and_invalid_quaternion():
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.3, -1.2, 2.0]).as_matrix()
    T[:3, 3] = [0.1, -0.2, 0.3]
    np.testing.assert_allclose(cv.pose_to_matrix(cv.matrix_to_pose(T)), T, atol=1e-12)
    from geometry_msgs.msg import Pose, Quaternion
    np.testing.assert_allclose(cv.pose_to_matrix(Pose()), np.eye(4))              # ROS default: w = 1
    zero = Pose(orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=0.0))
    assert not np.all(np.isfinite(cv.pose_to_matrix(zero)))                      # rejected downstream
