"""Voxel map and the update ratio of Algorithm 3, against hand-computed examples."""
import numpy as np
import pytest
from regrasp_common.core.voxel_map import VoxelMap, new_voxels, update_ratio


V = 0.01  # 1 cm voxels keep the hand computation readable


def centers(ijk):
    return (np.asarray(ijk, float) + 0.5) * V


def test_one_point_per_voxel_with_mean_position_and_color():
    m = VoxelMap(V)
    pts = np.array([[0.001, 0.001, 0.001], [0.009, 0.009, 0.009], [0.015, 0.001, 0.001]])
    cols = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]])
    m.insert(pts, cols)
    assert len(m) == 2
    order = np.argsort(m.points()[:, 0])
    np.testing.assert_allclose(m.points()[order[0]], [0.005, 0.005, 0.005])
    np.testing.assert_allclose(m.colors()[order[0]], [0.5, 0, 0.5])
    np.testing.assert_allclose(m.points()[order[1]], pts[2])
    # Adding the same points again changes counts, not the occupied voxels.
    m.insert(pts, cols)
    assert len(m) == 2 and m.counts().sum() == 6


def test_merge_equals_inserting_everything_at_once():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-0.05, 0.05, (500, 3)), rng.uniform(-0.05, 0.05, (400, 3))
    ca, cb = rng.uniform(0, 1, (500, 3)), rng.uniform(0, 1, (400, 3))
    m1, m2, both = VoxelMap(V), VoxelMap(V), VoxelMap(V)
    m1.insert(a, ca)
    m2.insert(b, cb)
    m1.merge(m2)
    both.insert(np.vstack([a, b]), np.vstack([ca, cb]))
    np.testing.assert_array_equal(m1.keys, both.keys)
    np.testing.assert_allclose(m1.points(), both.points())
    np.testing.assert_allclose(m1.colors(), both.colors())


def test_update_ratio_hand_computed():
    P, Pi = VoxelMap(V), VoxelMap(V)
    P.insert(centers([[0, 0, 0], [1, 0, 0], [2, 0, 0]]), np.full((3, 3), 0.5))
    # (0,0,0) is in P; (2,1,0) touches P's (2,0,0); (5,5,5) and (5,5,6) are new surface.
    Pi.insert(centers([[0, 0, 0], [2, 1, 0], [5, 5, 5], [5, 5, 6]]), np.full((4, 3), 0.5))
    # Exact voxels: 3 new -> u = 3 / (3 + 3).
    assert new_voxels(P, Pi, radius_voxels=0) == 3
    assert update_ratio(P, Pi, radius_voxels=0) == (pytest.approx(0.5), 3)
    # Neighbourhood of one voxel: (2,1,0) counts as already seen -> u = 2 / (3 + 2).
    assert update_ratio(P, Pi, radius_voxels=1) == (pytest.approx(0.4), 2)


def test_update_ratio_edge_cases():
    P, Pi = VoxelMap(V), VoxelMap(V)
    assert update_ratio(P, Pi) == (1.0, 0)          # nothing seen: never finished
    Pi.insert(centers([[0, 0, 0]]), [[1, 1, 1]])
    assert update_ratio(P, Pi) == (1.0, 1)          # first grasp: all new
    P.merge(Pi)
    assert update_ratio(P, Pi) == (0.0, 0)          # nothing new


def test_rejects_mismatched_sizes():
    m = VoxelMap(V)
    with pytest.raises(ValueError):
        m.insert(np.zeros((3, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError):
        m.merge(VoxelMap(0.005))
