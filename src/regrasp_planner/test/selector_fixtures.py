"""Hand-built candidate sets for the selector tests (paper and view-aware)."""
import numpy as np
from scipy.spatial.transform import Rotation

from regrasp_planner.core.graph import Edge, Node, ObservationGraph

W = 0.05


def pose(t, rotvec=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


FAR = [pose([0.6 * k, 3.0, 0.0]) for k in range(1, 4)]   # far from everything held before


def graph_with(current: Node, candidates: list[Node]) -> ObservationGraph:
    g = ObservationGraph([current] + candidates, [])
    for c in candidates:
        g.add_edge(Edge(0, c.index, np.zeros(1)))
    return g
