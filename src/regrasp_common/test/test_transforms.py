"""Transforms and quaternions: one behaviour for every package."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from regrasp_common.core import transforms as tf


def random_rigid(rng):
    return tf.from_rotvec_translation(rng.normal(size=3), rng.normal(size=3))


def test_pose_round_trip_and_positive_w():
    rng = np.random.default_rng(0)
    for _ in range(50):
        T = random_rigid(rng)
        p, q = tf.matrix_to_pose(T)
        assert q[3] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-12
        np.testing.assert_allclose(tf.pose_to_matrix(p, q), T, atol=1e-12)
        np.testing.assert_allclose(tf.pose_to_matrix(p, -q), T, atol=1e-12)   # q and -q: one rotation


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0)])
def test_half_turns_keep_their_axis(axis):
    """Near 180 degrees the trace is ~ -1: the extraction must pick the largest component."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    for angle in (np.pi, np.pi - 1e-7):
        R = Rotation.from_rotvec(angle * a).as_matrix()
        q = tf.matrix_to_quaternion(R)
        np.testing.assert_allclose(tf.quaternion_to_matrix(q), R, atol=1e-9)
        assert abs(abs(q[:3] @ a) - np.sin(angle / 2)) < 1e-9


def test_scalar_first_is_mujocos_order():
    q_xyzw = np.array([0.1, -0.2, 0.3, 0.9])
    q_wxyz = np.roll(q_xyzw, 1)
    np.testing.assert_allclose(tf.quaternion_to_matrix(q_wxyz, scalar_first=True), tf.quaternion_to_matrix(q_xyzw))
    R = tf.quaternion_to_matrix(q_xyzw)
    np.testing.assert_allclose(tf.matrix_to_quaternion(R, scalar_first=True),
                               np.roll(tf.matrix_to_quaternion(R), 1), atol=1e-12)


@pytest.mark.parametrize("q", [(0, 0, 0, 0), (np.nan, 0, 0, 1), (np.inf, 0, 0, 1)])
def test_zero_or_non_finite_quaternion_is_a_value_error(q):
    with pytest.raises(ValueError, match="zero or not finite"):
        tf.quaternion_to_matrix(q)
    with pytest.raises(ValueError, match="zero or not finite"):
        tf.pose_to_matrix([0, 0, 0], q)


def test_non_finite_position_and_wrong_sizes_are_value_errors():
    with pytest.raises(ValueError, match="position"):
        tf.pose_to_matrix([0, np.nan, 0], [0, 0, 0, 1])
    with pytest.raises(ValueError, match="4 components"):
        tf.quaternion_to_matrix([0, 0, 1])


def test_unnormalized_quaternion_is_normalized():
    np.testing.assert_allclose(tf.quaternion_to_matrix([0, 0, 0, 5.0]), np.eye(3), atol=1e-15)


def test_rotation_angles():
    rng = np.random.default_rng(1)
    for _ in range(20):
        A, B = random_rigid(rng), random_rigid(rng)
        expected = np.linalg.norm(Rotation.from_matrix(A[:3, :3].T @ B[:3, :3]).as_rotvec())
        assert tf.angle_between(A, B) == pytest.approx(expected, abs=1e-7)
        assert tf.angle_between(A[:3, :3], B[:3, :3]) == pytest.approx(expected, abs=1e-7)
        assert tf.rotation_angle(tf.invert(A) @ B) == pytest.approx(expected, abs=1e-7)
    assert tf.rotation_angle(np.diag([1.0, -1.0, -1.0])) == pytest.approx(np.pi)


def test_invert_and_transform_points():
    rng = np.random.default_rng(2)
    T = random_rigid(rng)
    np.testing.assert_allclose(tf.invert(T) @ T, np.eye(4), atol=1e-12)
    p = rng.normal(size=(5, 3))
    np.testing.assert_allclose(tf.transform_points(tf.invert(T), tf.transform_points(T, p)), p, atol=1e-12)


def test_small_vector_helpers_equal_numpy_bit_for_bit():
    """cross3 and vector_norm stand in for np.cross and np.linalg.norm in the IK loops:
    the solvers' iterates stay the same only if every result is numpy's to the last bit."""
    rng = np.random.default_rng(0)
    for scale in (1e-7, 1.0, 1e5):
        a, b = rng.normal(0.0, scale, (2, 3000, 3))
        for x, y in zip(a, b):
            assert tf.cross3(x, y).tobytes() == np.cross(x, y).tobytes()
            assert tf.vector_norm(x) == np.linalg.norm(x)
        assert tf.cross3(a[0], [1.0, 0, 0]).tobytes() == np.cross(a[0], [1.0, 0, 0]).tobytes()
        for n in (6, 9):                      # the solvers' error vectors
            for e in rng.normal(0.0, scale, (1000, n)):
                assert tf.vector_norm(e) == np.linalg.norm(e)
