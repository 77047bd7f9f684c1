"""Algorithm 2 (paper selector) on hand-built candidate sets: each of its three branches."""
import sys
from pathlib import Path

import numpy as np
import pytest

from regrasp_planner.core.graph import Edge, Node, ObservationGraph
from regrasp_planner.core.selectors import (HeldGrasp, SelectionContext, UnknownSelector, make_selector,
                                            paper_split, selector_names)

sys.path.insert(0, str(Path(__file__).parent))
from selector_fixtures import FAR, W, graph_with, pose  # noqa: E402

def ctx(planner, graph, history, seed=0):
    return SelectionContext(graph, 0, history, np.random.default_rng(seed), planner.placement)


def test_registry():
    assert "paper" in selector_names()
    assert make_selector("paper").name == "paper"
    with pytest.raises(UnknownSelector, match="unknown selector 'nope'"):
        make_selector("nope")


def test_branch1_random_among_non_colliding(planner):
    # Held: left at the origin (now), right at (0, 0, -1) before. Candidates (right arm):
    # two far away (no collision), one on the previous right grasp, one on the current left one.
    cur = Node(0, 0, "left", pose([0, 0, 0]), W)
    prev_right = HeldGrasp(pose([0, 0, -1.0]), "right", W)
    cands = [Node(1, 1, "right", FAR[0], W), Node(2, 2, "right", pose([0, 0.01, -1.0]), W),
             Node(3, 3, "right", FAR[1], W), Node(4, 4, "right", pose([0.01, 0, 0]), W)]
    g = graph_with(cur, cands)
    hist = [prev_right, HeldGrasp(cur.pose, "left", W)]
    split = paper_split(ctx(planner, g, hist), [1, 2, 3, 4])
    assert sorted(split.no_collision) == [1, 3]
    assert split.collide_other_hand == [4]
    assert [c for c, _ in split.collide_same_hand] == [2]
    firsts = {make_selector("paper").rank(ctx(planner, g, hist, seed))[0] for seed in range(20)}
    assert firsts == {1, 3}                                   # random, but only among Gnc
    r = make_selector("paper").rank(ctx(planner, g, hist, 5))
    assert set(r[:2]) == {1, 3} and r[2:] == [4, 2]           # then Gcpa, then Gcps


def test_branch2_other_hand_collisions_before_same_hand(planner):
    cur = Node(0, 0, "left", pose([0, 0, 0]), W)
    prev_left = HeldGrasp(pose([0, 0, -1.0]), "left", W)
    prev_right = HeldGrasp(pose([0, 0, 1.0]), "right", W)
    # Right-arm candidates: 1 and 3 overlap left grasps (other hand), 2 overlaps the
    # previous right grasp (same hand).
    cands = [Node(1, 1, "right", pose([0.01, 0, 0]), W), Node(2, 2, "right", pose([0, 0.01, 1.0]), W),
             Node(3, 3, "right", pose([0, 0.01, -1.0]), W)]
    g = graph_with(cur, cands)
    hist = [prev_right, prev_left, HeldGrasp(cur.pose, "left", W)]
    s = paper_split(ctx(planner, g, hist), [1, 2, 3])
    assert s.no_collision == [] and sorted(s.collide_other_hand) == [1, 3]
    r = make_selector("paper").rank(ctx(planner, g, hist, 1))
    assert set(r[:2]) == {1, 3} and r[2] == 2


def test_branch3_largest_minimum_rotation_first(planner):
    cur = Node(0, 0, "left", pose([0, 0, 0]), W)
    prev_a = HeldGrasp(pose([0, 0, -1.0]), "right", W)
    prev_b = HeldGrasp(pose([0, 0, 1.0], (0, 0, 0.9)), "right", W)
    # Every candidate overlaps a previous right-hand grasp; rotations to the colliding
    # grasps: c1 -> 0.2 (prev_a), c2 -> 0.6 (prev_a), c3 -> |0.9 - 0.5| = 0.4 (prev_b).
    cands = [Node(1, 1, "right", pose([0, 0, -1.0], (0, 0, 0.2)), W),
             Node(2, 2, "right", pose([0, 0, -1.0], (0, 0, 0.6)), W),
             Node(3, 3, "right", pose([0, 0, 1.0], (0, 0, 0.5)), W)]
    g = graph_with(cur, cands)
    hist = [prev_a, prev_b, HeldGrasp(cur.pose, "left", W)]
    s = paper_split(ctx(planner, g, hist), [1, 2, 3])
    assert s.no_collision == [] and s.collide_other_hand == []
    angles = dict(s.collide_same_hand)
    assert angles[1] == pytest.approx(0.2) and angles[2] == pytest.approx(0.6) and angles[3] == pytest.approx(0.4)
    assert make_selector("paper").rank(ctx(planner, g, hist)) == [2, 3, 1]


def test_only_graph_neighbors_are_candidates(planner):
    cur = Node(0, 0, "left", pose([0, 0, 0]), W)
    g = ObservationGraph([cur, Node(1, 1, "right", FAR[0], W), Node(2, 2, "right", FAR[1], W)], [])
    g.add_edge(Edge(0, 2, np.zeros(1)))
    assert make_selector("paper").rank(ctx(planner, g, [HeldGrasp(cur.pose, "left", W)])) == [2]
    g2 = ObservationGraph([cur], [])
    assert make_selector("paper").rank(ctx(planner, g2, [])) == []
