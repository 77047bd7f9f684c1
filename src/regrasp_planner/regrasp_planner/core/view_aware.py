"""A view-aware next-grasp selector: hand over to the grasp whose views show the most
of what is still unseen.

The paper's Algorithm 2 picks the grasp least like the earlier ones and hopes its views
fill the gaps; it never asks what those views would show. Here the unseen part is
estimated on line from what the robot knows: samples of the observed cloud's convex
hull with no observed point near them (where earlier grippers hid the object, and what
no view reached yet), less the samples a view already taken looked at: a tour that
looked at a piece of the hull and saw nothing there found that the hull is not the
object's surface (a cup's opening, the gaps between a brick's studs), and no grasp
will add it. What remains, as a share of the hull's surface, is the predicted unseen
fraction. Each candidate node's reachable views (view IK at the posture after the
handover) are ray cast against the hull and the candidate's own hand, and the
candidate that would see the most unseen samples comes first; the share of the hull
surface the best one would see is the prediction the finish rule (`core/finish.py`)
compares with r. Candidates with the same gain (within a small tolerance) keep the
paper's order, so the paper's preference for dissimilar grasps still breaks ties and
supplies the alternatives.

The open boundary of the seen surface (points with no neighbour on one side) marks
unseen surface too, but not robustly: the rim of a thin wall (a cup's lip) is such a
boundary for any neighbourhood wider than the wall, and a boundary has a length, not the
area behind it. The hull less what was looked at gives an area, and is what is used.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from regrasp_common.core.metrics import sample_surface

from .selectors import PaperSelector, SelectionContext, register_selector


def hull_surface_samples(points: np.ndarray, faces: np.ndarray, spacing: float,
                         seed: int = 0) -> np.ndarray:
    """Roughly uniform samples on a triangle mesh (about one per spacing^2 of area, at
    most 20000: the finish rule's ray casts grow with them)."""
    return sample_surface(points, faces, spacing, seed, max_count=20000)


def unseen_targets(hull_points: np.ndarray, hull_faces: np.ndarray, observed: np.ndarray,
                   spacing: float = 0.005, gap: float = 0.006, looked_at=None) -> np.ndarray:
    """Hull samples farther than `gap` from every observed point, less those `looked_at`
    (points -> mask: a view already taken looked there) says were looked at: the surface
    still to see."""
    targets = _farther_than(hull_surface_samples(hull_points, hull_faces, spacing), observed, gap)
    if len(targets) and looked_at is not None:
        targets = targets[~np.asarray(looked_at(targets), bool)]
    return targets


def unseen_fraction(hull_points: np.ndarray, hull_faces: np.ndarray, observed: np.ndarray,
                    spacing: float = 0.005, gap: float = 0.006, looked_at=None) -> float:
    """Share of the hull's surface still to see (unseen_targets per hull sample): about
    1/6 for a cube seen on five faces, 0 for one seen all round."""
    n = len(hull_surface_samples(hull_points, hull_faces, spacing))
    return len(unseen_targets(hull_points, hull_faces, observed, spacing, gap, looked_at)) / max(n, 1)


def _farther_than(samples: np.ndarray, observed: np.ndarray, gap: float) -> np.ndarray:
    if len(samples) == 0 or len(observed) == 0:
        return samples
    d, _ = cKDTree(np.asarray(observed, float)).query(samples, distance_upper_bound=gap)
    return samples[~np.isfinite(d)]


@register_selector("view_aware")
class ViewAwareSelector:
    """Most unseen hull surface visible from the candidate's reachable views first;
    the paper's order among equals and for whatever is not scored."""

    name = "view_aware"

    def __init__(self, spacing: float = 0.005, gap: float = 0.006, tie: float = 0.05,
                 max_scored: int = 24):
        self.spacing, self.gap, self.tie, self.max_scored = spacing, gap, tie, max_scored
        self.last_gains: dict[int, int] = {}     # node -> unseen samples it would see (inspection)
        self.last_targets = 0
        # Share of the hull surface the best candidate would add: an estimate of the next
        # grasp's update ratio (Algorithm 3) made before handing over; -1 when unknown.
        self.predicted_update_ratio = -1.0
        # Share of the hull surface still to see (no point on it, no view taken looked at
        # it); -1 when unknown.
        self.predicted_unseen_fraction = -1.0
        self._samples = 0

    def predicted_for(self, node: int) -> float:
        """Estimated update ratio of handing over to `node` (-1: not scored in the last rank)."""
        if self.predicted_update_ratio < 0:
            return -1.0
        if self.last_targets == 0:
            return 0.0
        g = self.last_gains.get(node)
        return -1.0 if g is None else g / max(self._samples, 1)

    def rank(self, ctx: SelectionContext) -> list[int]:
        order = PaperSelector().rank(ctx)
        self.last_gains, self.last_targets, self.predicted_update_ratio, self._samples = {}, 0, -1.0, 0
        self.predicted_unseen_fraction = -1.0
        if not order or ctx.views_see is None or ctx.hull is None or ctx.model_points is None:
            return order
        samples = hull_surface_samples(ctx.hull.points, ctx.hull.faces, self.spacing)
        observed = ctx.observed_points if ctx.observed_points is not None else ctx.model_points
        targets = _farther_than(samples, observed, self.gap)
        if len(targets) and ctx.toured_see is not None:
            targets = targets[~np.asarray(ctx.toured_see(targets), bool)]
        self.last_targets, self._samples = len(targets), len(samples)
        self.predicted_unseen_fraction = len(targets) / max(len(samples), 1)
        if len(targets) == 0:
            self.predicted_update_ratio = 0.0
            return order
        scored = order[:self.max_scored]
        gains = {c: int(np.count_nonzero(ctx.views_see(c, targets))) for c in scored}
        self.last_gains = gains
        best = max(gains.values())
        self.predicted_update_ratio = best / max(len(samples), 1)
        if best == 0:
            return order
        # Gains within `tie` of each other count as equal: the paper's order decides.
        bucket = {c: int(np.floor((best - g) / max(self.tie * best, 1.0))) for c, g in gains.items()}
        ranked = sorted(scored, key=lambda c: (bucket[c], order.index(c)))
        return ranked + order[self.max_scored:]
