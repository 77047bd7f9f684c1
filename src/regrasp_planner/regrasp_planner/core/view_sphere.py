"""View sphere (paper Sec. III-A): which of the 20 icosahedron views a node can reach.

For one node (grasp, arm) the object frame moves with the hand, so a view is a
camera pose relative to the holding hand: view IK on arm + head. Speed comes from
(a) exploring the views across the icosahedron's face adjacency, warm-starting
each solve from its already-solved neighbors, (b) few restarts (a view that
fails from three good seeds is unreachable in practice), (c) a cache per node.
Each solution is checked for self collision and for the held object's hull
against the robot (the holding hand may touch it).
"""
from __future__ import annotations

import dataclasses
import hashlib
import time

import numpy as np

from regrasp_common.core.kinematics import Kinematics
from regrasp_common.core.robot import ARM_JOINTS, HEAD_JOINTS

from .collision import CollisionModel
from .icosahedron import view_directions, view_neighbors
from .visibility import OcclusionScene, hand_meshes


@dataclasses.dataclass
class ViewSolution:
    index: int
    direction: np.ndarray
    q: np.ndarray                 # full reduced configuration
    distance: float
    camera_in_object: np.ndarray  # 4x4
    visible_fraction: float = -1.0


@dataclasses.dataclass
class NodeViews:
    reachable: list[ViewSolution]  # in visiting order
    unreachable: list[int]
    seconds: float
    ik_calls: int
    center: np.ndarray | None = None   # view sphere center in the object frame

    @property
    def count(self) -> int:
        return len(self.reachable)


def _key(*arrays) -> str:
    h = hashlib.sha1()
    for a in arrays:
        h.update(np.ascontiguousarray(np.round(np.asarray(a, float), 5)).tobytes())
    return h.hexdigest()


class ViewPlanner:
    """Reachable, collision-free views per node, cached."""

    def __init__(self, kin: Kinematics, collision: CollisionModel | None, grippers: dict,
                 min_distance: float = 0.5, max_distance: float = 0.9, restarts: int = 2,
                 max_iterations: int = 60, cache_size: int = 4096):
        self.kin, self.collision, self.grippers = kin, collision, grippers
        self.min_distance, self.max_distance = min_distance, max_distance
        self.restarts, self.max_iterations = restarts, max_iterations
        self.directions = view_directions()
        self.neighbors = view_neighbors()
        self._cache: dict[str, NodeViews] = {}
        self.cache_size = cache_size
        self._faces: dict = {}
        self.joint_names = {a: list(ARM_JOINTS[a]) + list(HEAD_JOINTS) for a in ARM_JOINTS}

    def plan(self, arm: str, hand_in_object: np.ndarray, width: float, center: np.ndarray,
             q_start: np.ndarray, hull_points: np.ndarray | None = None,
             model_points: np.ndarray | None = None, seed: int = 0) -> NodeViews:
        hull_key = np.zeros(1) if hull_points is None else np.r_[len(hull_points), np.sum(hull_points, 0)]
        model_key = np.zeros(1) if model_points is None else np.r_[len(model_points), np.sum(model_points, 0)]
        key = arm + _key(hand_in_object, [width], center, hull_key, model_key, q_start)
        if key in self._cache:
            return self._cache[key]
        t0 = time.perf_counter()
        G = np.asarray(hand_in_object, float)
        attached = []
        if self.collision is not None and hull_points is not None and len(hull_points) >= 4:
            gm = self.grippers[arm]
            try:
                attached = [self.collision.attach(gm.hand_frame, hull_points, gm.hand_links, np.linalg.inv(G))]
            except Exception:  # degenerate hull (flat cloud): no attached body
                attached = []
        # Start with the view nearest to where the camera already is.
        cam = self.kin.camera_in_object(q_start, arm, G)
        d0 = cam[:3, 3] - center
        start = int(np.argmax(self.directions @ (d0 / (np.linalg.norm(d0) + 1e-12))))
        solved: dict[int, ViewSolution] = {}
        failed: list[int] = []
        frontier = [start]
        seen = {start}
        calls = 0
        order = []
        while frontier:
            i = frontier.pop(0)
            order.append(i)
            for j in self.neighbors[i]:
                if j not in seen:
                    seen.add(j)
                    frontier.append(j)
        for i in order:
            seeds = [solved[j].q for j in self.neighbors[i] if j in solved]
            q0 = seeds[0] if seeds else q_start
            res = self.kin.view_ik(arm, G, center, self.directions[i], q0, self.min_distance,
                                   self.max_distance, seed=seed * 7919 + i, restarts=self.restarts,
                                   max_iterations=self.max_iterations, seeds=seeds[1:] + [q_start])
            calls += 1
            if res.success and self.collision is not None and self.collision.in_collision(res.q, attached):
                res.success = False
            if not res.success:
                failed.append(i)
                continue
            T = self.kin.camera_in_object(res.q, arm, G)
            solved[i] = ViewSolution(i, self.directions[i].copy(), res.q,
                                     float(np.linalg.norm(T[:3, 3] - center)), T)
        if model_points is not None and len(model_points) and solved:
            meshes = []
            if hull_points is not None and len(hull_points) >= 4:
                faces = self._hull_faces(hull_points)
                if faces is not None:
                    meshes.append((hull_points, faces))
            meshes += hand_meshes(self.grippers[arm].pieces(self.grippers[arm].position_for_width(width)), G)
            scene = OcclusionScene(meshes)
            for s in solved.values():
                s.visible_fraction = float(scene.visible(s.camera_in_object[:3, 3], model_points).mean())
        from .icosahedron import visiting_order
        tour = visiting_order(list(solved), self.directions[start])
        out = NodeViews([solved[i] for i in tour], sorted(failed), time.perf_counter() - t0, calls,
                        np.asarray(center, float).copy())
        if len(self._cache) >= self.cache_size:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = out
        return out

    def _hull_faces(self, hull_points: np.ndarray) -> np.ndarray | None:
        """Triangles of the hull of `hull_points` (None: degenerate); kept per point set, as
        every node of a next-grasp search asks about the same hull."""
        pts = np.ascontiguousarray(hull_points, dtype=float)
        key = (pts.shape, pts.tobytes())
        if key not in self._faces:
            from scipy.spatial import ConvexHull
            try:
                faces = ConvexHull(pts).simplices
            except Exception:
                faces = None
            if len(self._faces) >= 8:
                self._faces.clear()
            self._faces[key] = faces
        return self._faces[key]
