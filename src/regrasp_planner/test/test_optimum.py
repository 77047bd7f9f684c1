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


def fewest_by_enumeration(g, observed, start, done, max_depth):
    """Fewest re-grasps of any walk from start whose union of observations is `done`."""
    def walks(path, depth):
        if len(path) == depth + 1:
            yield path
            return
        for j in g.neighbors(path[-1]):
            yield from walks(path + [j], depth)
    for depth in range(max_depth + 1):
        for w in walks([start], depth):
            m = np.zeros_like(observed[start])
            for i in w:
                m |= observed[i]
            if done(m):
                return depth
    return None


def enumerate_optimum(g, observed, start, max_depth):
    """Shortest walk from start whose union covers everything the component can see."""
    full = np.zeros_like(observed[start])
    for i in g.component(start):
        full |= observed[i]
    return fewest_by_enumeration(g, observed, start, lambda m: np.array_equal(m, full), max_depth)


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


def enumerate_min_samples(g, observed, start, need, max_depth):
    """Fewest re-grasps of any walk from start observing at least `need` samples."""
    return fewest_by_enumeration(g, observed, start, lambda m: m.sum() >= need, max_depth)


@pytest.mark.parametrize("trial", range(8))
def test_min_samples_target_is_exact_and_bounded_by_any_walk(trial):
    """The optimum at another walk's coverage (Table I's (b)) is the fewest re-grasps reaching
    as many samples, so it never exceeds that walk's re-grasps."""
    rng = np.random.default_rng(100 + trial)
    g = random_graph(rng, n=8, p=0.5)
    observed = {i: rng.random(50) < 0.25 for i in range(len(g.nodes))}
    for start in range(len(g.nodes)):
        if not g.neighbors(start):
            continue
        walk = [start]
        for _ in range(4):                      # a random walk, like a selector's
            walk.append(int(rng.choice(g.neighbors(walk[-1]))))
        m = np.zeros(50, bool)
        for i in walk:
            m |= observed[i]
        got = bfs_optimum(g, observed, start, max_depth=6, min_samples=int(m.sum()))
        assert got.exhaustive
        assert got.regrasps is not None and got.regrasps <= len(walk) - 1, (trial, start)
        assert got.regrasps == enumerate_min_samples(g, observed, start, int(m.sum()), 6)
        reached = np.zeros(50, bool)
        for i in got.path:
            reached |= observed[i]
        assert reached.sum() >= m.sum()


def test_a_search_cut_short_says_so():
    rng = np.random.default_rng(7)
    g = random_graph(rng, n=10, p=0.9)
    observed = {i: rng.random(200) < 0.1 for i in range(len(g.nodes))}
    assert bfs_optimum(g, observed, 0, max_depth=6).exhaustive
    cut = bfs_optimum(g, observed, 0, max_depth=6, max_states=3)
    assert not cut.exhaustive
