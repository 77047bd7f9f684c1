"""The paper's view points: centers of the 20 faces of a regular icosahedron
(a geodesic dome around the object), as unit directions in the object frame."""
from __future__ import annotations

import functools

import numpy as np


@functools.lru_cache(maxsize=1)
def icosahedron() -> tuple[np.ndarray, np.ndarray]:
    """(12 unit vertices, 20 faces with outward winding)."""
    p = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0],
                  [0, -1, p], [0, 1, p], [0, -1, -p], [0, 1, -p],
                  [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]], float)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                  [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                  [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                  [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    return v, f


@functools.lru_cache(maxsize=1)
def _directions() -> np.ndarray:
    v, f = icosahedron()
    c = v[f].mean(axis=1)
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    c.setflags(write=False)
    return c


def view_directions() -> np.ndarray:
    """(20, 3) unit directions from the object center towards the camera."""
    return _directions().copy()


def view_neighbors() -> list[list[int]]:
    """Faces sharing an edge (3 each): warm-start order for view IK."""
    _, f = icosahedron()
    edges = [set(map(frozenset, ((a, b), (b, c), (c, a)))) for a, b, c in f]
    return [[j for j in range(20) if j != i and edges[i] & edges[j]] for i in range(20)]


def visiting_order(reachable: list[int], start_direction: np.ndarray | None = None) -> list[int]:
    """Greedy nearest-neighbor tour over view directions (short head/arm motions)."""
    d = _directions()
    todo = list(reachable)
    if not todo:
        return []
    cur = max(todo, key=lambda i: d[i] @ start_direction) if start_direction is not None else todo[0]
    order = [cur]
    todo.remove(cur)
    while todo:
        cur = max(todo, key=lambda i: d[i] @ d[order[-1]])
        order.append(cur)
        todo.remove(cur)
    return order
