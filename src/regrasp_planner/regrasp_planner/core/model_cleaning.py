"""The model the planner builds hulls from: the observed cloud without what is not the
object's surface (isolated outliers, the self filter's leftovers of the hands)."""
from __future__ import annotations

import numpy as np


def clean_model(points: np.ndarray, hand_pieces_in_object: list[np.ndarray], radius: float = 0.01,
                min_neighbors: int = 4, margin: float = 0.008,
                earlier_pieces_in_object: list[np.ndarray] = (), earlier_margin: float = 0.005) -> np.ndarray:
    """Points the hull may be built from: points inside the holding hand (inflated by
    `margin`), inside the hands of earlier grasps (inflated by `earlier_margin`: the model
    keeps those hands' self-filter leftovers, a few millimetres of finger surface each),
    and isolated outliers would blow the convex hull up around a hand and block every
    handover. The holding hand's leftovers reach a few millimetres past its pieces (the
    encoders' error), hence the larger margin.

    Isolated points are judged after the hands are cut out: a leftover's neighbours are
    the finger surface around it, so it is isolated only once they are gone -- a lone
    point left at the edge of a cut would otherwise set where a pad stops."""
    from scipy.spatial import cKDTree
    pts = np.asarray(points, float).reshape(-1, 3)
    keep = ~inside_pieces(pts, hand_pieces_in_object, margin) & ~inside_pieces(pts, earlier_pieces_in_object,
                                                                              earlier_margin)
    pts = pts[keep]
    if len(pts) >= 50:
        tree = cKDTree(pts)
        d, _ = tree.query(pts, k=min_neighbors + 1)
        r = max(radius, 3.0 * float(np.median(d[:, 1])))    # sparse clouds keep their points
        pts = pts[d[:, min_neighbors] <= r]                 # >= min_neighbors others within r
    return pts


def inside_pieces(points: np.ndarray, pieces: list[np.ndarray], margin: float) -> np.ndarray:
    """Mask of the points inside one of the convex pieces (vertex sets) grown by `margin` (m)."""
    from scipy.spatial import ConvexHull, QhullError
    pts = np.asarray(points, float).reshape(-1, 3)
    inside = np.zeros(len(pts), bool)
    for v in pieces:
        try:
            eq = ConvexHull(v).equations
        except (QhullError, ValueError):
            continue
        inside |= np.all(pts @ eq[:, :3].T + eq[:, 3] <= margin, axis=1)
    return inside
