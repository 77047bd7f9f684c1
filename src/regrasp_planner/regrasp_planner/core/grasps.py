"""Grasp candidates on the convex hull of the observed cloud (paper Sec. III-C).

The paper used OpenRAVE's grasp planner on the hull; we sample antipodal
parallel-jaw grasps on it: a contact on a hull face, the opposite contact where
the inward normal ray leaves the hull, both inside the friction cones, the width
within the gripper's opening; then several approach directions around the
closing axis, each checked against the hull with the hand's real geometry
(fingertips may touch: they hold the object). Candidates are deduplicated and
spread over the object, and the result is deterministic for a seed.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from regrasp_common.core.transforms import angle_between

from .collision import Extent, PlacementChecker, convex


@dataclasses.dataclass
class GraspCandidate:
    id: int
    pose: np.ndarray          # 4x4 hand (gripper_<arm>_base_link) pose in the object frame
    width: float              # contact distance (m)
    score: float              # >= 0, higher is better
    contacts: np.ndarray      # (2, 3) contact points (object frame)
    approach: np.ndarray      # unit direction the fingers extend along (object frame)
    wall: bool = False        # across a wall, a fingertip inside the hull (wall_grasps.py)
    com_offset: float = float("nan")   # hull centroid to the contact line (m)
    support: float = float("nan")      # wall grasps: least fingertip contact support


class GraspError(ValueError):
    """The cloud cannot yield grasp candidates (message says why)."""


@dataclasses.dataclass
class Hull:
    points: np.ndarray        # hull vertices
    faces: np.ndarray
    normals: np.ndarray       # outward face normals
    offsets: np.ndarray       # n.x + off = 0 on the face plane
    centroid: np.ndarray
    areas: np.ndarray

    @classmethod
    def of(cls, cloud: np.ndarray, min_points: int = 10, min_extent: float = 0.002) -> "Hull":
        cloud = np.asarray(cloud, float).reshape(-1, 3)
        cloud = cloud[np.all(np.isfinite(cloud), axis=1)]
        if len(cloud) < min_points:
            raise GraspError(f"model cloud has {len(cloud)} points; need at least {min_points} for a hull")
        ext = cloud.max(0) - cloud.min(0)
        if ext.min() < min_extent:
            raise GraspError(f"model cloud is degenerate (flat or a line: extents {np.round(ext * 1000, 1)} mm)")
        try:
            h = ConvexHull(cloud)
        except QhullError as e:
            raise GraspError(f"model cloud is degenerate: its convex hull failed "
                             f"({str(e).splitlines()[0]})") from None
        keep = np.unique(h.simplices)
        remap = -np.ones(len(cloud), int)
        remap[keep] = np.arange(len(keep))
        pts = cloud[keep]
        faces = remap[h.simplices]
        eq = h.equations
        # Orient faces outward (qhull's simplices have arbitrary winding).
        tri = pts[faces]
        n_w = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        flip = np.einsum("ij,ij->i", n_w, eq[:, :3]) < 0
        faces[flip] = faces[flip][:, ::-1]
        areas = 0.5 * np.linalg.norm(n_w, axis=1)
        return cls(pts, faces, eq[:, :3], eq[:, 3], solid_centroid(pts, faces), areas)

    def eroded_points(self, depth: float) -> np.ndarray:
        """Vertices of the hull shrunk by `depth` (every face moved inwards): what the
        hand must not enter. Touching within `depth` is contact, not collision (the
        finger links' convex hulls bulge by about a millimeter)."""
        from scipy.spatial import HalfspaceIntersection
        hs = np.hstack([self.normals, (self.offsets + depth)[:, None]])
        try:
            return HalfspaceIntersection(hs, self.centroid).intersections
        except Exception:  # thinner than 2 * depth somewhere: keep the hull itself
            return self.points

    def exit_point(self, p: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, int]:
        """Where the ray p + t d (p inside/on the hull) leaves it, and the face index."""
        nd = self.normals @ d
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -(self.normals @ p + self.offsets) / nd
        t[nd <= 1e-9] = np.inf
        t[t < 1e-6] = np.inf
        k = int(np.argmin(t))
        return p + t[k] * d, k


def solid_centroid(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Centroid of the solid a closed triangle mesh bounds (uniform density): the best
    guess of an unknown object's center of mass from its hull. The mean of the hull's
    vertices is not: a cloud's hull has many vertices where the surface curves (a
    bottle's shoulder and neck) and few on flat faces, which put it 30 mm from the
    center of mass on the bottle and let contact lines 57 mm from it pass a 35 mm limit."""
    ref = points.mean(0)
    tri = points[faces] - ref
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0   # signed (outward faces)
    total = float(vol.sum())
    if not np.isfinite(total) or abs(total) < 1e-12:
        return ref
    return ref + (vol[:, None] * tri.sum(axis=1) / 4.0).sum(0) / total


def contact_support(points: np.ndarray, pose: np.ndarray, gripper, width: float, band: float = 0.004,
                    cell: float = 0.004) -> np.ndarray:
    """Per fingertip: the fraction of its face that the object's points (within `band` of
    the planned contact plane) cover, on a `cell` grid -- how broad the contact is.

    A thin rim or wall, an edge, or a fingertip hanging past the end of the object
    covers little of it: such grasps pivot or slide out of the hand (paper Fig. 7), while
    a face or a cylinder's side under every fingertip holds. The planned contact planes
    are the hull contacts, so an opening on the hull (a bowl seen from above: only its
    rim is material) covers only where there is material."""
    pts = np.asarray(points, float)
    R, t = pose[:3, :3], pose[:3, 3]
    c = gripper.grasp_center_for_width(width)
    ca, aa = gripper.closing_axis, gripper.approach_axis
    ba = np.cross(ca, aa)
    near = np.linalg.norm(pts - (R @ c + t), axis=1) < 0.5 * width + 0.12
    p = (pts[near] - t) @ R - c                       # hand frame, origin at the grasp center
    y, xb, za = p @ ca, p @ ba, p @ aa + c @ aa
    out = []
    for side, b_lo, b_hi, a_lo, a_hi in gripper.fingertip_windows(width):
        m = (np.abs(y - side * 0.5 * width) < band) & (xb > b_lo) & (xb < b_hi) & (za > a_lo) & (za < a_hi)
        nb, na = max(int(np.ceil((b_hi - b_lo) / cell)), 1), max(int(np.ceil((a_hi - a_lo) / cell)), 1)
        if not m.any():
            out.append(0.0)
            continue
        ib = np.clip(((xb[m] - b_lo) / cell).astype(int), 0, nb - 1)
        ia = np.clip(((za[m] - a_lo) / cell).astype(int), 0, na - 1)
        out.append(len(np.unique(ib * na + ia)) / float(nb * na))
    return np.array(out)


def grasp_candidates(cloud: np.ndarray, grippers: dict, placement: PlacementChecker | None = None,
                     max_candidates: int = 40, seed: int = 0, samples: int = 400,
                     approaches: int = 8, friction: float = 0.4, min_width: float = 0.01,
                     width_margin: float = 0.008, clearance: float = 0.01,
                     dedup_distance: float = 0.012, dedup_angle: float = 0.35,
                     hull: Hull | None = None, avoid: list = (),
                     max_com_offset: float = 0.035, contact_tolerance: float = 0.002,
                     min_support: float = 0.12, weak_fallback: bool = True,
                     depths: tuple = (0.0,), max_overhang: float = np.inf) -> list[GraspCandidate]:
    """Antipodal grasps on the cloud's convex hull, best first, spread over the object.
    `avoid`: (arm, pose, width) placements (e.g. the hand holding the object now)
    that a candidate must not overlap. `max_com_offset`: largest distance (m) from
    the hull centroid to the contact line: a parallel-jaw grasp lets the object
    pivot about that line until its center of mass hangs below it, so a far line
    means the object swings in the hand after the handover. `min_support`: every fingertip
    must cover at least this fraction of its face with object points at the planned contact
    (`contact_support`): grasps on thin rims, walls and edges, or with a fingertip past the
    end of the object, are dropped (kept only when nothing else is left and `weak_fallback`).
    `depths`: offsets (m) by which the hand is moved along its fingers onto the contacts,
    tried in order; the first placement that clears the hull and `avoid` is kept (deep
    grasps first: an object whose bulk lies past the contact line pivots out of the fingers).
    `max_overhang`: largest distance (m) the hull centroid may lie past the contacts along the
    fingers; farther ones are weak like narrow contacts."""
    hull = Hull.of(cloud) if hull is None else hull
    gm = grippers["left"]                      # both hands share one geometry
    placement = placement or PlacementChecker(grippers)
    max_w = gm.max_width - width_margin
    rng = np.random.default_rng(seed)
    eroded = hull.eroded_points(contact_tolerance)
    hull_geom, hull_extent = convex(eroded), Extent(eroded)
    cone = np.arctan(friction)
    # Contacts: area-weighted samples on hull faces.
    idx = rng.choice(len(hull.faces), size=samples, p=hull.areas / hull.areas.sum())
    u, v = rng.random((2, samples))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    tri = hull.points[hull.faces[idx]]
    p1s = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    raw = []
    too_wide, narrowest = 0, np.inf
    for p1, f1 in zip(p1s, idx):
        n1 = hull.normals[f1]
        p2, f2 = hull.exit_point(p1 - 1e-5 * n1, -n1)
        w = float(np.linalg.norm(p2 - p1))
        if w < min_width:
            continue
        axis = (p1 - p2) / w
        a1 = np.arccos(np.clip(axis @ n1, -1, 1))
        a2 = np.arccos(np.clip(-axis @ hull.normals[f2], -1, 1))
        if a1 > cone or a2 > cone:
            continue
        if w > max_w:
            too_wide += 1
            narrowest = min(narrowest, w)
            continue
        quality = np.cos(a1) * np.cos(a2)
        off = (hull.centroid - p2) - ((hull.centroid - p2) @ axis) * axis
        com_offset = float(np.linalg.norm(off))
        if com_offset > max_com_offset:
            continue
        quality *= 1.0 - 0.5 * com_offset / max(max_com_offset, 1e-6)
        # Approach directions: around the closing axis, phase drawn per contact.
        e1 = np.cross(axis, [1.0, 0, 0])
        if np.linalg.norm(e1) < 0.1:
            e1 = np.cross(axis, [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        phase = rng.uniform(0, 2 * np.pi)
        for k in range(approaches):
            th = phase + 2 * np.pi * k / approaches
            a = np.cos(th) * e1 + np.sin(th) * e2
            # Fingers extend along a, towards the object: the palm stays on the -a side.
            T, _ = gm.hand_pose_for_contacts(p1, p2, a, clearance=0.0)
            mid = 0.5 * (p1 + p2)
            raw.append((quality, w, T, np.array([p1, p2]), a, mid, com_offset))
    if not raw:
        if too_wide:
            raise GraspError(f"the object is too big for the gripper: the narrowest antipodal width found is "
                             f"{narrowest * 1000:.0f} mm, the gripper opens {gm.max_width * 1000:.0f} mm "
                             f"(usable {max_w * 1000:.0f} mm)")
        raise GraspError("no antipodal grasp found on the model's hull")
    # Score: antipodality, the contact line near the center, a comfortable width (the
    # breadth of the contact, from the cloud, is checked per pick below).
    scored = []
    for quality, w, T, cts, a, mid, off in raw:
        s = quality * (1.0 - 0.5 * w / gm.max_width)
        scored.append((s, w, T, cts, a, mid, off))
    pts_all = np.asarray(cloud, float).reshape(-1, 3)
    weak: list[GraspCandidate] = []
    # Farthest-point order over (grasp center, approach), weighted by score: the graph
    # needs placements all over the object, not the best face many times. Each pick is
    # then checked (duplicates, hand vs hull, hand vs avoided placements).
    feats = np.array([np.r_[t[5] / 0.05, t[4]] for t in scored])
    weight = 0.5 + np.array([t[0] for t in scored])
    alive = np.ones(len(scored), bool)
    first = int(np.argmax(weight))
    dist = np.full(len(scored), np.inf)
    kept: list[GraspCandidate] = []
    pick = first
    while alive.any() and len(kept) < max_candidates:
        alive[pick] = False
        s, w, T, cts, a, mid, off = scored[pick]
        ok = not any(np.linalg.norm(g.pose[:3, 3] - T[:3, 3]) < dedup_distance
                     and angle_between(g.pose, T) < dedup_angle for g in kept)
        if ok:
            # As deep in the hand as the hull lets it (same contacts, pads touching them nearer
            # the palm): the object's bulk past the contact line, towards the fingertips, is
            # what pivots and slides out of the fingers on a view tour.
            ok = False
            for d in depths:
                Td = T.copy()
                Td[:3, 3] += a * d
                # Closed on the object (only the pads touch it) and opened for the approach.
                if placement.gripper_hits_object("left", Td, w, hull_geom, extent=hull_extent) or \
                        placement.gripper_hits_object("left", Td, w, hull_geom, clearance=clearance,
                                                      extent=hull_extent):
                    continue
                if any(placement.grippers_collide("left", Td, w, arm, P, pw) for arm, P, pw in avoid):
                    continue
                ok, T = True, Td
                break
        if ok:
            support = float(contact_support(pts_all, T, gm, w).min())
            cand = GraspCandidate(len(kept), T, w, float(max(s, 0.0)) * min(1.0, support / 0.4) ** 0.5, cts, a,
                                  com_offset=off)
            # How far the centroid lies past the contacts along the fingers (towards the
            # fingertips): a round body held on its palm side is squeezed out of the pads.
            overhang = float((np.linalg.inv(T) @ np.r_[hull.centroid, 1.0])[:3] @ gm.approach_axis
                             - gm.grasp_center_for_width(w) @ gm.approach_axis)
            if support < min_support or overhang > max_overhang:
                weak.append(cand)     # a rim, a wall, an edge, the bulk past the fingers: only if nothing else
                ok = False
        if ok:
            kept.append(cand)
            dist = np.minimum(dist, np.linalg.norm(feats - feats[pick], axis=1))
        if not alive.any():
            break
        score_now = np.where(alive, np.minimum(dist, 1e6) * weight, -1.0)
        pick = int(np.argmax(score_now))
    if not kept and weak and weak_fallback:
        kept = weak[:max_candidates]
    if not kept and weak:
        raise GraspError(f"no antipodal grasp with broad contact: every fingertip must cover "
                         f">= {min_support:.0%} of its face, the centroid within {max_overhang * 1000:.0f} mm "
                         f"past the contacts ({len(weak)} grasps on rims, walls or edges or too shallow)")
    if not kept and avoid:
        raise GraspError("every antipodal grasp on the hull overlaps the hand holding the object")
    if not kept:
        raise GraspError("every antipodal grasp on the hull collides with the hull (hand too big for "
                         "the object's graspable parts)")
    return [dataclasses.replace(c, id=i) for i, c in enumerate(kept)]
