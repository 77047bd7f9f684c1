"""Optimum with known shape (the paper's Algorithm 4): fewest re-grasps by breadth-first search.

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
    # False when max_states cut the search short: `regrasps` is then only an upper bound
    # (or None although a sequence might exist)
    exhaustive: bool = True


def bfs_optimum(graph: ObservationGraph, observed: dict[int, np.ndarray], start: int,
                max_depth: int = 8, max_states: int = 200000, target: float = 1.0,
                min_samples: int | None = None) -> OptimumResult:
    """Algorithm 4 of the paper: the fewest re-grasps from `start`, by breadth-first search
    of the observation graph, until every coverable sample is observed.

    `observed[i]` = bool mask of the samples node i observes (already within thr); nodes
    missing from `observed` observe nothing. A walk (start, n1, n2, ...) observes the union
    of its nodes' masks; it is complete when that union holds every sample some node of
    the start's component observes (Algorithm 4's finish test with the never-visible
    samples excluded), or the fraction `target` of them, or at least `min_samples` samples
    (which overrides `target`: a count taken from another walk on the same graph needs no
    rounding). The search is exact: a state (node, observed set) is dropped only when a
    state at the same node, reached in no more re-grasps, has observed a superset of it,
    and no continuation can then do better from the dropped one."""
    comp = graph.component(start)
    n = len(next(iter(observed.values()))) if observed else 0
    zero = np.zeros(n, bool)
    masks = {i: _bits(observed.get(i, zero)) for i in comp}
    full = 0
    for i in comp:
        full |= masks[i]
    total = n
    full_count = bin(full).count("1")
    never = total - full_count
    if min_samples is not None:
        need = int(min(max(min_samples, 0), full_count))
    else:
        need = int(np.ceil(min(max(target, 0.0), 1.0) * full_count - 1e-9))

    def cov(m: int) -> float:
        return bin(m).count("1") / full_count if full_count else 1.0

    level = {(start, masks[start]): [start]}
    kept: dict[int, list[int]] = {start: [masks[start]]}    # per node: the undominated sets so far
    expanded = 0
    exhaustive = True
    best = (masks[start], [start])
    for depth in range(max_depth + 1):
        for (node, m), path in level.items():
            if bin(m).count("1") >= need:
                return OptimumResult(depth, path, cov(m), never, total, expanded, exhaustive)
            if bin(m).count("1") > bin(best[0]).count("1"):
                best = (m, path)
        if depth == max_depth:
            break
        nxt: dict = {}
        for (node, m), path in level.items():
            if expanded > max_states:
                exhaustive = False
                break
            for j in graph.neighbors(node):
                m2 = m | masks[j]
                key = (j, m2)
                if key not in nxt:
                    nxt[key] = path + [j]
                    expanded += 1
        # Drop states dominated at the same node by one reached in as few re-grasps or
        # fewer (a subset of its coverage): whatever follows them, the other does as well.
        by_node: dict[int, list] = {}
        for (j, m2), p in nxt.items():
            by_node.setdefault(j, []).append((m2, p))
        level = {}
        for j, lst in by_node.items():
            lst.sort(key=lambda t: -bin(t[0]).count("1"))
            old = kept.setdefault(j, [])
            new: list[int] = []
            for m2, p in lst:
                if any((m2 | k) == k for k in old) or any((m2 | k) == k for k in new):
                    continue
                new.append(m2)
                level[(j, m2)] = p
            # Sets of earlier levels that a new one contains can no longer dominate anything new.
            old[:] = [k for k in old if not any((k | m2) == m2 for m2 in new)] + new
        if not level:
            break
    return OptimumResult(None, best[1], cov(best[0]), never, total, expanded, exhaustive)
