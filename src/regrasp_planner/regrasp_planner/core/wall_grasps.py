"""Grasps across a wall of the object where its convex hull is not the object: a bowl's rim,
a vessel's side, with one finger inside.

The hull grasps (grasps.py) can only put the pads on the hull, and a bowl's hull offers
nothing but grasps across its height with a fingertip over its opening (the model has no
points there) or on the thin rim. A person takes a bowl by its rim, the fingers on both
sides of the wall; so does the sim's reset (bowl seeds 0 and 2, widths 31 and 36 mm across
a tilted wall). These grasps are found on the cloud itself: a hand orientation around a
sampled point's normal, the points between the pads give the width (a connected slab, with
room for a finger on either side), and the hand's convex pieces, closed at that width and
open along the approach, must hold no model point. The same cloud as a thin triangle skin
(`skin`) then stands in for the hull where the hand comes near the object (the last
stretch in, the release, the first stretch out).
"""
from __future__ import annotations

import dataclasses

import fcl
import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from regrasp_common.core.transforms import angle_between

from .collision import convex
from .grasps import GraspCandidate, contact_support


# How deep inside the hull (m) a fingertip of a wall grasp reaches, at least: the hull's own
# grasps touch it at their pads, within the model's noise.
WALL_DEPTH = 0.006


class HandVolumes:
    """The hand's convex pieces as half-space sets (hand frame), per 1 mm of opening."""

    def __init__(self, gripper):
        self.gm = gripper
        self._cache: dict = {}

    def pieces(self, width: float):
        key = int(np.ceil(min(width, self.gm.max_width) * 1000 - 1e-9))   # per 1 mm, rounded up
        if key not in self._cache:
            out = []
            for p in self.gm.pieces(self.gm.position_for_width(key / 1000.0)):
                eq = ConvexHull(p.vertices).equations
                out.append((eq, p.vertices.min(0), p.vertices.max(0), p.fingertip))
            lo = np.min([o[1] for o in out], axis=0)
            hi = np.max([o[2] for o in out], axis=0)
            self._cache[key] = (out, lo, hi)
        return self._cache[key]

    def hits(self, points_hand: np.ndarray, width: float, tol: float, tip_tol: float) -> bool:
        """Is any point (hand frame) deeper than tol (tip_tol for fingertips) inside a piece?"""
        pieces, lo, hi = self.pieces(width)
        p = points_hand[np.all((points_hand > lo) & (points_hand < hi), axis=1)]
        if not len(p):
            return False
        for eq, lo, hi, tip in pieces:
            t = tip_tol if tip else tol
            m = np.all((p > lo + t) & (p < hi - t), axis=1)
            if not m.any():
                continue
            inside = np.all(p[m] @ eq[:, :3].T + eq[:, 3] < -t, axis=1)
            if inside.any():
                return True
        return False


def _run_top(y: np.ndarray, y0: float, room: float) -> float:
    """The top of the run of values around y0 with no gap wider than `room`."""
    ys = np.sort(y[y >= y0 - 1e-9])
    top = y0
    for v in ys:
        if v - top > room:
            break
        top = max(top, v)
    return float(top)


def _facing_contact(y: np.ndarray, start: float, lo: float, hi: float, room: float) -> float | None:
    """The nearest pad plane at or beyond `lo` (up to `hi`) from `start` along +y, for a
    pad facing -y: some point within 3 mm below it and none in `room` above it (the finger)."""
    ys = np.sort(y[(y > start + lo - 0.003) & (y < start + hi + room)])
    for k, v in enumerate(ys):
        if v < start + lo:
            continue
        if v > start + hi:
            return None
        nxt = ys[k + 1] if k + 1 < len(ys) else np.inf
        if nxt - v > room:
            return float(v)
    return None


def wall_grasp_candidates(cloud: np.ndarray, gripper, hull, placement, seed: int = 0, tries: int = 1000,
                          max_candidates: int = 20, min_width: float = 0.012, width_margin: float = 0.008,
                          max_tilt_deg: float = 45.0, finger_room: float = 0.014, max_com_offset: float = 0.035,
                          min_support: float = 0.12, min_tip_support: float = 0.05,
                          approach_distance: float = 0.06, avoid: list = (), dedup_distance: float = 0.012,
                          dedup_angle: float = 0.35, first_id: int = 0) -> list[GraspCandidate]:
    """Grasps with the pads on both sides of a wall, that the hull grasps cannot have: a
    fingertip goes inside the hull (otherwise the hull sampler has it already).

    `finger_room`: free space the model must leave beyond each pad (the finger's
    thickness); `min_width`: the sim's pads cannot squeeze anything thinner; the rest as
    for hull grasps. Deterministic for a seed."""
    pts = np.asarray(cloud, float).reshape(-1, 3)
    if len(pts) < 50:
        return []
    depth_in = -(pts @ hull.normals.T + hull.offsets).max(axis=1)
    deep = depth_in > 0.0035    # the far side of a 4 mm wall, past the model's noise
    if deep.sum() < 6:
        # The model is its hull: no surface it shows lies inside, so no fingertip can go
        # in beside a wall (6: the fewest points the sampler fits a wall's normal to).
        return []
    rng = np.random.default_rng(seed + 7)
    tree = cKDTree(pts)
    hull_geom = convex(hull.eroded_points(WALL_DEPTH))
    # Where a wall ends at the hull (a rim): points on the hull with model points inside it
    # close by. Most anchors are drawn there, the rest anywhere.
    rims = np.zeros(len(pts), bool)
    if deep.any():
        d, _ = cKDTree(pts[deep]).query(pts, distance_upper_bound=0.012)
        rims = (depth_in < 0.002) & np.isfinite(d)
    rim_idx = np.flatnonzero(rims)
    gm = gripper
    vols = gm.__dict__.setdefault("_wall_volumes", HandVolumes(gm))   # cached with the gripper
    hc, ha = gm.closing_axis, gm.approach_axis
    hb = np.cross(hc, ha)
    max_w = gm.max_width - width_margin
    windows = gm.fingertip_windows(0.5 * (min_width + max_w))
    b_lo, b_hi = min(w[1] for w in windows), max(w[2] for w in windows)
    a_lo, a_hi = min(w[3] for w in windows), max(w[4] for w in windows)
    reach = float(np.linalg.norm([max(abs(b_lo), abs(b_hi)), a_hi, gm.max_width])) + 0.02
    out: list[GraspCandidate] = []
    tilt_max = np.radians(max_tilt_deg)
    for _ in range(tries):
        if len(out) >= max_candidates:
            break
        on_rim = bool(len(rim_idx)) and rng.random() < 0.7
        k = int(rng.choice(rim_idx)) if on_rim else int(rng.integers(len(pts)))
        p = pts[k]
        nb = pts[tree.query_ball_point(p, 0.008)]
        if len(nb) < 6:
            continue
        n = np.linalg.svd(nb - nb.mean(0), full_matrices=False)[2][-1]
        # Closing axis: the wall's normal, tilted (a tilted pinch spans more of a thin wall).
        e1 = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        tilt, phi = rng.uniform(0.25 * tilt_max, tilt_max), rng.uniform(0, 2 * np.pi)
        u = np.cos(tilt) * n + np.sin(tilt) * (np.cos(phi) * e1 + np.sin(phi) * e2)
        # Approach: any direction across u.
        f1 = np.cross(u, [1.0, 0, 0]) if abs(u[0]) < 0.9 else np.cross(u, [0, 1.0, 0])
        f1 /= np.linalg.norm(f1)
        f2 = np.cross(u, f1)
        th = rng.uniform(0, 2 * np.pi)
        a = np.cos(th) * f1 + np.sin(th) * f2
        if on_rim:
            # Over the rim, the fingers down along the wall (into the hull face the rim is
            # on), give or take 20 deg: the pads then cover the wall from its edge down.
            nh = hull.normals[int(np.argmax(p @ hull.normals.T + hull.offsets))]
            down = -(nh - (nh @ u) * u)
            if np.linalg.norm(down) > 0.3:
                down /= np.linalg.norm(down)
                turn = rng.uniform(-np.radians(20), np.radians(20))
                a = np.cos(turn) * down + np.sin(turn) * np.cross(u, down)
        R = np.column_stack([u, a, np.cross(u, a)]) @ np.column_stack([hc, ha, hb]).T
        # The anchor on one side's pads, somewhere along the fingers and across a fingertip.
        side = 1.0 if rng.random() < 0.5 else -1.0
        tips = [wd for wd in windows if wd[0] == side]
        _, t_lo, t_hi, _, _ = tips[int(rng.integers(len(tips)))]
        # A rim near the palm end of the pads (the sim's reset: the rim just below the palm),
        # anything else anywhere along them.
        depth = rng.uniform(a_lo + 0.002, a_lo + 0.015) if on_rim else rng.uniform(a_lo + 0.005, a_hi - 0.005)
        across = rng.uniform(t_lo + 0.002, t_hi - 0.002)
        near = pts[tree.query_ball_point(p, reach)]
        # Hand frame with the origin put so that the anchor is at (across, y=0, depth).
        t0 = p - R @ (hb * across + ha * depth)
        q = (near - t0) @ R
        yb, yc, ya = q @ hb, q @ hc, q @ ha
        inside = (ya > a_lo) & (ya < a_hi) & (np.abs(yc) < 2 * gm.max_width)
        in_a = inside & np.any([(yb > lo) & (yb < hi) for sd, lo, hi, _, _ in windows if sd > 0], axis=0)
        in_b = inside & np.any([(yb > lo) & (yb < hi) for sd, lo, hi, _, _ in windows if sd < 0], axis=0)
        # Each pad stops at the first surface it meets in its fingertips' windows: the end of
        # the run of points through the anchor on its side, the nearest run the other pad
        # meets at min_width or more on the other (with room for the finger beyond both).
        if side < 0:   # side B (on -closing, closing towards +)
            y_lo = -_run_top(-yc[in_b], 0.0, finger_room)
            y_hi = _facing_contact(yc[in_a], y_lo, min_width, max_w, finger_room)
        else:
            y_hi = _run_top(yc[in_a], 0.0, finger_room)
            neg = _facing_contact(-yc[in_b], -y_hi, min_width, max_w, finger_room)
            y_lo = None if neg is None else -neg
        if y_lo is None or y_hi is None:
            continue
        w = y_hi - y_lo
        # Pads centered on the slab (the grasp center lies on the approach axis).
        c = gm.grasp_center_for_width(w)
        t = t0 + R @ (hc * (0.5 * (y_lo + y_hi) - c @ hc))
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        qh = (near - t) @ R
        # Closed at w: nothing inside the hand but the pads' contact; open: nothing at all,
        # also backed off along the fingers (the way in).
        if vols.hits(qh, w, 0.0015, 0.003):
            continue
        if any(vols.hits(qh + ha * d, gm.max_width, 0.0015, 0.0015) for d in (0.0, 0.5 * approach_distance,
                                                                             approach_distance)):
            continue
        # Only what the hull grasps cannot do: some fingertip inside the hull.
        if not is_wall_grasp(placement, "left", T, w, hull_geom):
            continue
        com_offset = _line_distance(hull.centroid, T[:3, 3] + R @ c, R @ hc)
        if com_offset > max_com_offset:
            continue
        # Every fingertip on the wall: a thin wall covers little of each (less than the hull
        # grasps' broad-contact rule asks), but in the sim's hold test the bowl's wall grasps
        # with all three fingertips touching held (2 of 3) and those with one over nothing
        # pivoted or fell (5 of 5).
        support = float(contact_support(near, T, gm, w).min())
        if support < max(min_support, min_tip_support):
            continue
        if any(placement.grippers_collide("left", T, w, arm, P, pw) for arm, P, pw in avoid):
            continue
        if any(np.linalg.norm(g.pose[:3, 3] - T[:3, 3]) < dedup_distance
               and angle_between(g.pose, T) < dedup_angle for g in out):
            continue
        quality = (1.0 - 0.5 * com_offset / max(max_com_offset, 1e-6)) if np.isfinite(max_com_offset) else 0.5
        score = quality * (1.0 - 0.5 * w / gm.max_width) * min(1.0, support / 0.4) ** 0.5
        mid = T[:3, 3] + R @ c
        cts = np.array([mid + R @ hc * (0.5 * w), mid - R @ hc * (0.5 * w)])
        out.append(GraspCandidate(first_id + len(out), T, float(w), float(score), cts, R @ ha, wall=True,
                                  com_offset=com_offset, support=support))
    out.sort(key=lambda g: -g.score)
    return [dataclasses.replace(g, id=first_id + k) for k, g in enumerate(out)]


def _line_distance(x: np.ndarray, p: np.ndarray, d: np.ndarray) -> float:
    v = x - p
    return float(np.linalg.norm(v - (v @ d) * d))


def is_wall_grasp(placement, arm: str, pose: np.ndarray, width: float, hull_geom: fcl.Convex) -> bool:
    """Is a fingertip of this grasp inside the (eroded) hull `hull_geom`? Then the hull cannot
    stand for the object near that hand."""
    return placement.fingertips_in_object(arm, pose, width, hull_geom)


def skin(points: np.ndarray, radius: float = 0.003) -> fcl.BVHModel:
    """The cloud as a triangle soup, a small octahedron of `radius` at every point: a
    non-convex stand-in for the object where the hand reaches inside its hull."""
    p = np.asarray(points, float).reshape(-1, 3)
    offs = radius * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    verts = (p[:, None, :] + offs[None]).reshape(-1, 3)
    tri = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    faces = (np.arange(len(p))[:, None, None] * 6 + tri[None]).reshape(-1, 3)
    m = fcl.BVHModel()
    m.beginModel(len(verts), len(faces))
    m.addSubModel(verts, faces)
    m.endModel()
    return m
