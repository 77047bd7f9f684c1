"""The shared codec: PointCloud2 packing/unpacking written by hand (no sensor_msgs_py), poses."""
import struct

import numpy as np
import pytest

pytest.importorskip("sensor_msgs.msg", reason="needs the ROS message packages (source scripts/env.sh)")
from sensor_msgs.msg import PointCloud2, PointField  # noqa: E402

from regrasp_common import conversions as conv  # noqa: E402
from regrasp_common.core.pointcloud import finite_points  # noqa: E402


def test_round_trip_keeps_points_and_8bit_colors():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (500, 3)).astype(np.float32).astype(float)
    cols = rng.integers(0, 256, (500, 3)) / 255.0
    msg = conv.arrays_to_cloud(pts, cols, "rgbd_optical_frame")
    assert [f.name for f in msg.fields] == ["x", "y", "z", "rgb"]
    assert msg.point_step == 16 and msg.row_step == 16 * 500 and msg.is_dense
    p, c = conv.cloud_to_arrays(msg)
    np.testing.assert_array_equal(p, pts)
    np.testing.assert_allclose(c, cols, atol=1e-12)


def test_rgb_packing_is_the_pcl_convention():
    msg = conv.arrays_to_cloud(np.zeros((1, 3)), np.array([[1.0, 0.5, 0.0]]), "f")
    (bits,) = struct.unpack_from("<I", bytes(msg.data), 12)
    assert bits == (255 << 16) | (128 << 8) | 0


def handmade(big_endian=False, row_pad=0, color_type=PointField.UINT32, name="rgba"):
    """An organized 2x2 cloud with float64 xyz, padding bytes and a uint32 rgba field."""
    e = ">" if big_endian else "<"
    msg = PointCloud2()
    msg.height, msg.width, msg.point_step = 2, 2, 32
    msg.row_step = 2 * 32 + row_pad
    msg.is_bigendian = big_endian
    msg.fields = [PointField(name="x", offset=0, datatype=PointField.FLOAT64, count=1),
                  PointField(name="y", offset=8, datatype=PointField.FLOAT64, count=1),
                  PointField(name="z", offset=16, datatype=PointField.FLOAT64, count=1),
                  PointField(name=name, offset=28, datatype=color_type, count=1)]
    data = bytearray()
    for r in range(2):
        for k in range(2):
            i = 2 * r + k
            data += struct.pack(e + "ddd", i, -i, 0.5 * i) + b"\0" * 4 + struct.pack(e + "I", 0xFF000000 | (i * 60) << 16 | 7 << 8 | 200)
        data += b"\xAA" * row_pad
    msg.data = bytes(data)
    return msg


@pytest.mark.parametrize("big_endian", [False, True])
@pytest.mark.parametrize("row_pad", [0, 8])
def test_reads_other_layouts(big_endian, row_pad):
    p, c = conv.cloud_to_arrays(handmade(big_endian, row_pad))
    np.testing.assert_allclose(p, [[0, 0, 0], [1, -1, 0.5], [2, -2, 1.0], [3, -3, 1.5]])
    np.testing.assert_allclose(c[:, 0] * 255, [0, 60, 120, 180])
    np.testing.assert_allclose(c[:, 1:] * 255, [[7, 200]] * 4)


def test_colorless_cloud_gives_no_colors_and_bad_layouts_raise():
    msg = conv.arrays_to_cloud(np.ones((3, 3)), None, "f")
    p, c = conv.cloud_to_arrays(msg)
    assert c is None and p.shape == (3, 3)
    short = conv.arrays_to_cloud(np.ones((3, 3)), np.ones((3, 3)), "f")
    short.data = bytes(short.data)[:20]
    with pytest.raises(conv.ConversionError, match="too short"):
        conv.cloud_to_arrays(short)
    noz = handmade()
    noz.fields = [f for f in noz.fields if f.name != "z"]
    with pytest.raises(conv.ConversionError, match="no 'z' field"):
        conv.cloud_to_arrays(noz)
    with pytest.raises(conv.ConversionError, match="float32 or uint32"):
        conv.cloud_to_arrays(handmade(color_type=PointField.FLOAT64))


def test_empty_cloud():
    p, c = conv.cloud_to_arrays(conv.arrays_to_cloud(np.empty((0, 3)), np.empty((0, 3)), "f"))
    assert p.shape == (0, 3) and c.shape == (0, 3)


def test_8bit_colors_pack_like_their_0_to_1_floats_and_stamps_are_kept():
    """The sim sends uint8 colors, perception 0..1 floats: one packing for both."""
    from builtin_interfaces.msg import Time
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, (50, 3))
    u8 = rng.integers(0, 256, (50, 3)).astype(np.uint8)
    a = conv.arrays_to_cloud(pts, u8, "f", Time(sec=12, nanosec=250_000_000))
    b = conv.arrays_to_cloud(pts, u8 / 255.0, "f")
    assert bytes(a.data) == bytes(b.data)
    assert a.header.stamp.sec == 12 and a.header.stamp.nanosec == 250_000_000 and a.header.frame_id == "f"
    np.testing.assert_allclose(conv.cloud_to_arrays(a)[1] * 255.0, u8, atol=1e-9)


def test_nan_points_are_kept_by_the_reader_and_dropped_on_request():
    pts = np.array([[1.0, 2, 3], [np.nan, 0, 0], [4, 5, 6]])
    msg = conv.arrays_to_cloud(pts, np.full((3, 3), 0.5), "f")
    assert not msg.is_dense
    p, c = conv.cloud_to_arrays(msg)
    assert p.shape == (3, 3) and np.isnan(p[1, 0])
    fp, fc = finite_points(p, c)
    np.testing.assert_allclose(fp, [[1, 2, 3], [4, 5, 6]])
    assert fc.shape == (2, 3)
    with pytest.raises(conv.ConversionError, match="3 points but 2 colors"):
        conv.arrays_to_cloud(pts, np.zeros((2, 3)), "f")


def test_pose_round_trip_and_invalid_poses():
    from geometry_msgs.msg import Pose
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [0.1, 0.2, 0.3]
    msg = conv.matrix_to_pose_msg(T)
    np.testing.assert_allclose([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w],
                               [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)   # ROS' x y z w order
    np.testing.assert_allclose(conv.pose_msg_to_matrix(msg), T, atol=1e-12)
    np.testing.assert_allclose(conv.pose_msg_to_matrix(Pose()), np.eye(4))      # ROS default: w = 1
    bad = conv.matrix_to_pose_msg(T)
    bad.orientation.x = bad.orientation.y = bad.orientation.z = bad.orientation.w = 0.0
    with pytest.raises(conv.ConversionError, match="invalid pose: quaternion .* is zero or not finite"):
        conv.pose_msg_to_matrix(bad)
    far = conv.matrix_to_pose_msg(T)
    far.position.y = float("inf")
    with pytest.raises(ValueError, match="position"):
        conv.pose_msg_to_matrix(far)


def test_wrench_to_arrays_takes_stamped_or_bare_and_refuses_non_finite():
    from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
    w = Wrench(force=Vector3(x=1.0, y=-2.0, z=11.5), torque=Vector3(x=0.1, y=0.2, z=-0.3))
    for msg in (w, WrenchStamped(wrench=w)):
        f, t = conv.wrench_msg_to_arrays(msg)
        np.testing.assert_array_equal(f, [1.0, -2.0, 11.5])
        np.testing.assert_array_equal(t, [0.1, 0.2, -0.3])
    w.torque.y = float("nan")
    with pytest.raises(conv.ConversionError, match="wrench"):
        conv.wrench_msg_to_arrays(WrenchStamped(wrench=w))
