"""Optimum with known shape (paper Algorithm 4): fewest re-grasps by breadth-first search.

Each node's observation is simulated by ray casting the true mesh from the node's
reachable views, the holding hand included as an occluder. A surface sample is
"observed" when an observed sample lies within `thr` of it. A sequence of grasps
(a walk on the graph from the start node) is complete when every sample that
some node of the start's component can see is observed: samples no node can
ever see are excluded, and counted.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree

from .graph import ObservationGraph
from .visibility import OcclusionScene, hand_meshes


def simulate_observation(mesh_vertices: np.ndarray, mesh_faces: np.ndarray, samples: np.ndarray,
                         hand_pieces, hand_pose: np.ndarray, camera_positions: list[np.ndarray],
                         eps: float = 0.003) -> np.ndarray:
    """Mask of true-surface samples seen from the cameras past the hand (object frame)."""
    scene = OcclusionScene([(mesh_vertices, mesh_faces)] + hand_meshes(hand_pieces, hand_pose))
    seen = np.zeros(len(samples), bool)
    for o in camera_positions:
        seen |= scene.visible(np.asarray(o, float), samples, eps)
    return seen


def dilate(seen: np.ndarray, neighbors: list[np.ndarray]) -> np.ndarray:
    """Samples within thr of a seen sample (neighbors[i] = samples within thr of i)."""
    out = seen.copy()
    for i in np.flatnonzero(seen):
        out[neighbors[i]] = True
    return out


def neighbor_lists(samples: np.ndarray, thr: float) -> list[np.ndarray]:
    tree = cKDTree(samples)
    return [np.asarray(n, int) for n in tree.query_ball_point(samples, thr)]


def _bits(mask: np.ndarray) -> int:
    return int.from_bytes(np.packbits(mask.astype(np.uint8), bitorder="little").tobytes(), "little")


@dataclasses.dataclass
class OptimumResult:
    regrasps: int | None          # None: no sequence completes within max_depth
    path: list[int]               # node indices, start first
    coverage: float               # fraction of the visible-ever samples observed by the path
    never_visible: int            # samples no node of the start's component can see
    total_samples: int
    states_expanded: int


def bfs_optimum(graph: ObservationGraph, observed: dict[int, np.ndarray], start: int,
                max_depth: int = 8, max_states: int = 200000, target: float = 1.0) -> OptimumResult:
    """Minimum number of re-grasps from `start` whose union of observations covers
    every coverable sample (or the fraction `target` of them). `observed[i]` = bool
    mask of samples node i observes (already within thr). Nodes missing from
    `observed` observe nothing."""
    comp = graph.component(start)
    n = len(next(iter(observed.values()))) if observed else 0
    zero = np.zeros(n, bool)
    masks = {i: _bits(observed.get(i, zero)) for i in comp}
    full = 0
    for i in comp:
        full |= masks[i]
    total = n
    never = total - bin(full).count("1")
    full_count = bin(full).count("1")
    need = int(np.ceil(min(max(target, 0.0), 1.0) * full_count - 1e-9))

    def cov(m: int) -> float:
        return bin(m).count("1") / full_count if full_count else 1.0

    level = {(start, masks[start]): [start]}
    expanded = 0
    best = (masks[start], [start])
    for depth in range(max_depth + 1):
        for (node, m), path in level.items():
            if bin(m).count("1") >= need:
                return OptimumResult(depth, path, cov(m), never, total, expanded)
            if bin(m).count("1") > bin(best[0]).count("1"):
                best = (m, path)
        if depth == max_depth:
            break
        nxt: dict = {}
        for (node, m), path in level.items():
            for j in graph.neighbors(node):
                m2 = m | masks[j]
                key = (j, m2)
                if key not in nxt:
                    nxt[key] = path + [j]
                    expanded += 1
            if expanded > max_states:
                break
        # Drop states dominated at the same node (a subset of another's coverage).
        by_node: dict[int, list] = {}
        for (j, m2), p in nxt.items():
            by_node.setdefault(j, []).append((m2, p))
        level = {}
        for j, lst in by_node.items():
            lst.sort(key=lambda t: -bin(t[0]).count("1"))
            kept: list[int] = []
            for m2, p in lst:
                if any((m2 | k) == k for k in kept):
                    continue
                kept.append(m2)
                level[(j, m2)] = p
        if not level:
            break
    return OptimumResult(None, best[1], cov(best[0]), never, total, expanded)
