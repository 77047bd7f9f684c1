"""The view sphere: 20 face centers of a regular icosahedron."""
import numpy as np

from regrasp_planner.core.icosahedron import icosahedron, view_directions, view_neighbors, visiting_order


def test_twenty_unit_face_centers():
    d = view_directions()
    assert d.shape == (20, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(d.sum(axis=0), 0.0, atol=1e-12)       # symmetric dome
    assert len({tuple(np.round(x, 9)) for x in d}) == 20


def test_regular_icosahedron():
    v, f = icosahedron()
    assert v.shape == (12, 3) and f.shape == (20, 3)
    edges = {frozenset(e) for a, b, c in f for e in ((a, b), (b, c), (c, a))}
    assert len(edges) == 30                                           # Euler: V - E + F = 2
    lengths = [np.linalg.norm(v[a] - v[b]) for a, b in map(tuple, edges)]
    np.testing.assert_allclose(lengths, lengths[0], rtol=1e-12)       # all edges equal
    d = view_directions()
    for i, (a, b, c) in enumerate(f):
        n = np.cross(v[b] - v[a], v[c] - v[a])
        n /= np.linalg.norm(n)
        np.testing.assert_allclose(n, d[i], atol=1e-12)               # center = outward face normal


def test_neighbors_are_equidistant():
    d = view_directions()
    nb = view_neighbors()
    assert all(len(n) == 3 for n in nb)
    angles = [np.degrees(np.arccos(d[i] @ d[j])) for i in range(20) for j in nb[i]]
    # Adjacent face normals of a regular icosahedron: 180 - dihedral(138.19) = 41.81 deg.
    np.testing.assert_allclose(angles, 41.8103, atol=1e-3)
    assert all(i in nb[j] for i in range(20) for j in nb[i])


def test_visiting_order_is_a_permutation():
    order = visiting_order([3, 7, 1, 19, 12], np.array([0, 0, 1.0]))
    assert sorted(order) == [1, 3, 7, 12, 19]
