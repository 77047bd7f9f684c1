"""BFS optimum (Algorithm 4) against exhaustive enumeration on small hand-built graphs."""
import itertools

import numpy as np
import pytest

from regrasp_planner.core.graph import Edge, Node, ObservationGraph
from regrasp_planner.core.optimum import bfs_optimum, dilate, neighbor_lists


def random_graph(rng, n=7, p=0.45):
    nodes = [Node(i, i, ("left", "right")[i % 2], np.eye(4), 0.05) for i in range(n)]
    g = ObservationGraph(nodes, [])
    for a, b in itertools.combinations(range(n), 2):
        if nodes[a].arm != nodes[b].arm and rng.random() < p:
            g.add_edge(Edge(a, b, np.zeros(1)))
    return g


def enumerate_optimum(g, observed, start, max_depth):
    """Shortest walk from start whose union covers everything the component can see."""
    comp = g.component(start)
    full = np.zeros_like(observed[start])
    for i in comp:
        full |= observed[i]
    for depth in range(max_depth + 1):
        def walks(path):
            if len(path) == depth + 1:
                yield path
                return
            for j in g.neighbors(path[-1]):
                yield from walks(path + [j])
        for w in walks([start]):
            m = np.zeros_like(full)
            for i in w:
                m |= observed[i]
            if np.array_equal(m, full):
                return depth
    return None


@pytest.mark.parametrize("trial", range(12))
def test_bfs_equals_enumeration(trial):
    rng = np.random.default_rng(trial)
    g = random_graph(rng)
    n_pts = 40
    observed = {i: rng.random(n_pts) < 0.3 for i in range(len(g.nodes))}
    for start in range(len(g.nodes)):
        expect = enumerate_optimum(g, observed, start, 6)
        got = bfs_optimum(g, observed, start, max_depth=6)
        assert got.regrasps == expect, (trial, start)
        if got.regrasps is not None:
            path = got.path
            assert path[0] == start and len(path) == got.regrasps + 1
            assert all(g.edge(a, b) is not None for a, b in zip(path, path[1:]))
            assert got.coverage == 1.0


def test_never_visible_points_are_excluded_and_counted():
    nodes = [Node(0, 0, "left", np.eye(4), 0.05), Node(1, 1, "right", np.eye(4), 0.05),
             Node(2, 2, "left", np.eye(4), 0.05)]
    g = ObservationGraph(nodes, [Edge(0, 1, np.zeros(1)), Edge(1, 2, np.zeros(1))])
    obs = {0: np.array([1, 1, 0, 0, 0, 0], bool), 1: np.array([0, 0, 1, 0, 0, 0], bool),
           2: np.array([0, 0, 0, 1, 0, 0], bool)}
    r = bfs_optimum(g, obs, 0)
    assert r.regrasps == 2 and r.path == [0, 1, 2] and r.never_visible == 2
    assert bfs_optimum(g, obs, 0, target=0.75).regrasps == 1


def test_dilation_within_threshold():
    pts = np.array([[0, 0, 0], [0.004, 0, 0], [0.02, 0, 0]], float)
    nb = neighbor_lists(pts, 0.005)
    seen = np.array([True, False, False])
    np.testing.assert_array_equal(dilate(seen, nb), [True, True, False])
