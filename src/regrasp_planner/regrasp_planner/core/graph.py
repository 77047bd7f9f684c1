"""Dual-arm observation graph (paper Sec. IV).

Node = (grasp pose in the object frame, arm). Edge between two nodes when the
arms differ, the two hands do not overlap on the object, a handover posture
exists (both hands on the object, relative pose fixed by the two grasps, object
center in front of the robot) and that posture is collision-free (robot self
collision and the held object against the robot).

Building cost is dominated by handover IK, so the cheap tests run first and
each solve is warm-started from the last handover found for the same node.
"""
from __future__ import annotations

import dataclasses
import json
import time
from typing import Iterable, Sequence

import numpy as np

from regrasp_common.core.kinematics import Kinematics

from .collision import CollisionModel, PlacementChecker

ARMS = ("left", "right")


def other_arm(arm: str) -> str:
    return "right" if arm == "left" else "left"


@dataclasses.dataclass
class Node:
    index: int
    grasp_id: int
    arm: str
    pose: np.ndarray      # 4x4 hand pose in the object frame
    width: float
    score: float = 0.0
    wall: bool = False    # a fingertip inside the hull: the skin, not the hull, near this hand
    com_offset: float = float("nan")   # the model's centroid to the contact line (m)
    hold: object = None   # stability.Hold of this grasp (None: not assessed)


@dataclasses.dataclass
class Edge:
    a: int
    b: int
    q: np.ndarray         # handover configuration (full reduced q)


@dataclasses.dataclass
class ObservationGraph:
    nodes: list[Node]
    edges: list[Edge]
    build_seconds: float = 0.0
    pairs_tested: int = 0
    ik_calls: int = 0

    def __post_init__(self):
        self._adj: dict[int, dict[int, Edge]] = {n.index: {} for n in self.nodes}
        for e in self.edges:
            self._adj[e.a][e.b] = e
            self._adj[e.b][e.a] = e

    def add_edge(self, e: Edge) -> None:
        self.edges.append(e)
        self._adj[e.a][e.b] = e
        self._adj[e.b][e.a] = e

    def neighbors(self, i: int) -> list[int]:
        return sorted(self._adj[i])

    def edge(self, i: int, j: int) -> Edge | None:
        return self._adj.get(i, {}).get(j)

    def degree(self, i: int) -> int:
        return len(self._adj[i])

    def component(self, i: int) -> set[int]:
        seen, stack = {i}, [i]
        while stack:
            for j in self._adj[stack.pop()]:
                if j not in seen:
                    seen.add(j)
                    stack.append(j)
        return seen

    # -- dumps ------------------------------------------------------------------------
    def to_dict(self, reachable_views: dict[int, int] | None = None) -> dict:
        rv = reachable_views or {}
        return {
            "nodes": [{"index": n.index, "grasp_id": n.grasp_id, "arm": n.arm, "width": n.width,
                       "score": n.score, "pose": np.round(n.pose, 6).tolist(),
                       "reachable_views": rv.get(n.index, 0)} for n in self.nodes],
            "edges": [[e.a, e.b] for e in self.edges],
            "stats": {"nodes": len(self.nodes), "edges": len(self.edges), "build_seconds": self.build_seconds,
                      "pairs_tested": self.pairs_tested, "ik_calls": self.ik_calls},
        }

    def to_json(self, path: str, reachable_views: dict[int, int] | None = None) -> None:
        with open(path, "w") as f:
            json.dump(self.to_dict(reachable_views), f, indent=1)

    def to_dot(self, path: str | None = None) -> str:
        lines = ["graph observation_graph {", "  node [shape=circle, fontsize=9];"]
        for n in self.nodes:
            color = "steelblue" if n.arm == "left" else "firebrick"
            lines.append(f'  n{n.index} [label="{n.grasp_id}{n.arm[0].upper()}", color={color}];')
        for e in self.edges:
            lines.append(f"  n{e.a} -- n{e.b};")
        lines.append("}")
        text = "\n".join(lines) + "\n"
        if path:
            with open(path, "w") as f:
                f.write(text)
        return text


def front_point(kin: Kinematics) -> np.ndarray:
    """Where handovers happen: in front of the chest, between the shoulders, at a
    distance set by the arms' reach (read from the model, not hard-coded)."""
    (sl, reach), (sr, _) = kin.shoulder_reach("left"), kin.shoulder_reach("right")
    mid = 0.5 * (sl + sr)
    return mid + np.array([0.45 * reach, 0.0, -0.25 * reach])


class GraphBuilder:
    """Builds observation graphs from grasp candidates (placements, handover IK, collisions)."""

    def __init__(self, kin: Kinematics, collision: CollisionModel, grippers: dict,
                 placement: PlacementChecker | None = None, q_rest: np.ndarray | None = None,
                 restarts: int = 2, max_iterations: int = 80, center_tolerance: float = 0.08):
        self.kin, self.collision, self.grippers = kin, collision, grippers
        self.placement = placement or PlacementChecker(grippers)
        self.q_rest = kin.robot.neutral() if q_rest is None else np.asarray(q_rest, float)
        self.restarts, self.max_iterations = restarts, max_iterations
        self.center_tolerance = center_tolerance
        self.target = front_point(kin)
        self.ik_calls = 0

    def handover(self, a: Node, b: Node, hull_points: np.ndarray | None, center: np.ndarray,
                 seeds: Sequence[np.ndarray] = (), q0: np.ndarray | None = None,
                 seed: int = 0) -> np.ndarray | None:
        """Handover configuration between two nodes of different arms, or None."""
        if a.arm == b.arm:
            return None
        if self.placement.grippers_collide(a.arm, a.pose, a.width, b.arm, b.pose, b.width):
            return None
        left, right = (a, b) if a.arm == "left" else (b, a)
        # Warm starts: the measured posture (when given), the last handovers found for
        # this node, then the rest posture.
        q_init = self.q_rest if q0 is None else q0
        extra = list(seeds) + ([self.q_rest] if q0 is not None else [])
        self.ik_calls += 1
        res = self.kin.handover_ik(left.pose, right.pose, center, q_init, self.target,
                                   center_tol=self.center_tolerance, seed=seed, restarts=self.restarts,
                                   max_iterations=self.max_iterations, seeds=extra)
        if not res.success:
            return None
        if self.in_collision(res.q, left, right, hull_points):
            return None
        return res.q

    def in_collision(self, q, left: Node, right: Node, hull_points) -> bool:
        attached = []
        if hull_points is not None and len(hull_points) >= 4:
            allowed = set(self.grippers["left"].hand_links) | set(self.grippers["right"].hand_links)
            try:
                attached = [self.collision.attach(self.grippers["left"].hand_frame, hull_points, allowed,
                                                  np.linalg.inv(left.pose))]
            except Exception:
                attached = []
        return self.collision.in_collision(q, attached)

    def nodes_from(self, candidates: Iterable, arms: Sequence[str] = ARMS, start_index: int = 0) -> list[Node]:
        nodes = []
        for c in candidates:
            for arm in arms:
                nodes.append(Node(start_index + len(nodes), c.id, arm, c.pose, c.width, c.score,
                                  com_offset=getattr(c, "com_offset", float("nan"))))
        return nodes

    def build(self, nodes: list[Node], hull_points: np.ndarray | None, center: np.ndarray,
              only_from: Iterable[int] | None = None, seed: int = 0,
              q0: np.ndarray | None = None) -> ObservationGraph:
        """Edges between all node pairs of different arms (or only those touching
        `only_from`, which is what one on-line selection step needs)."""
        t0 = time.perf_counter()
        calls0 = self.ik_calls
        g = ObservationGraph(list(nodes), [])
        sources = list(only_from) if only_from is not None else [n.index for n in nodes if n.arm == "left"]
        by_index = {n.index: n for n in nodes}
        tested = 0
        done = set()
        for i in sources:
            a = by_index[i]
            last: list[np.ndarray] = []
            for b in nodes:
                if b.arm == a.arm or b.index == a.index:
                    continue
                key = (min(a.index, b.index), max(a.index, b.index))
                if key in done:
                    continue
                done.add(key)
                tested += 1
                q = self.handover(a, b, hull_points, center, seeds=last[-2:], seed=seed + tested, q0=q0)
                if q is not None:
                    g.add_edge(Edge(key[0], key[1], q))
                    last.append(q)
        g.build_seconds = time.perf_counter() - t0
        g.pairs_tested = tested
        g.ik_calls = self.ik_calls - calls0
        return g
