"""Observation graph: every edge satisfies the paper's definition; JSON / .dot dumps."""
import json

import numpy as np
import pytest

from regrasp_planner.core.grasps import Hull


@pytest.fixture(scope="module")
def box_graph(planner, box_cloud):
    cloud = box_cloud([0.05, 0.07, 0.12])
    hull = Hull.of(cloud)
    cands = planner.candidates(cloud, seed=2)[:12]
    nodes = planner.builder.nodes_from(cands)
    return planner.builder.build(nodes, hull.points, hull.centroid, seed=2), hull


def test_edges_follow_the_definition(planner, box_graph):
    g, hull = box_graph
    assert len(g.nodes) == 24 and len(g.edges) > 0
    robot, kin = planner.robot, planner.kin
    for e in g.edges:
        a, b = g.nodes[e.a], g.nodes[e.b]
        assert a.arm != b.arm                                                   # different arms
        assert not planner.placement.grippers_collide(a.arm, a.pose, a.width, b.arm, b.pose, b.width)
        left, right = (a, b) if a.arm == "left" else (b, a)
        TL, TR = robot.hand_pose(e.q, "left"), robot.hand_pose(e.q, "right")
        rel = np.linalg.inv(TL) @ TR
        np.testing.assert_allclose(rel, np.linalg.inv(left.pose) @ right.pose, atol=1.2e-2)   # IK solved
        center = (TL @ np.linalg.inv(left.pose) @ np.r_[hull.centroid, 1])[:3]
        assert np.linalg.norm(center - planner.builder.target) <= planner.builder.center_tolerance + 1e-6
        assert not planner.builder.in_collision(e.q, left, right, hull.points)  # collision-free
        assert robot.within_limits(e.q)
    # Pairs of the same arm are never connected.
    assert all(g.nodes[i].arm != g.nodes[j].arm for i in range(24) for j in g.neighbors(i))


def test_dumps(box_graph, tmp_path):
    g, _ = box_graph
    g.to_json(str(tmp_path / "g.json"), {0: 7})
    d = json.loads((tmp_path / "g.json").read_text())
    assert d["stats"]["nodes"] == 24 and len(d["edges"]) == len(g.edges)
    assert d["nodes"][0]["reachable_views"] == 7 and len(d["nodes"][0]["pose"]) == 4
    dot = g.to_dot(str(tmp_path / "g.dot"))
    assert dot.startswith("graph observation_graph {") and dot.count(" -- ") == len(g.edges)
