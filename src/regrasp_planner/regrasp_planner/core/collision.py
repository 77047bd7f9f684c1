"""The planner's one collision layer (python-fcl).

- Robot links: convex hulls of the URDF collision elements, posed by the full
  Pinocchio model (finger mimic joints follow the gripper joint).
- Allowed pairs: the SRDF's disabled pairs plus parent/child links.
- Broad phase: each piece's box in its link frame, moved to the world in one array
  operation per configuration; only pairs that are not allowed and whose boxes meet are
  asked of fcl, each piece posed when first asked. (fcl's own manager calls back into
  Python for every pair its spheres' boxes put near each other, allowed or not: 700-900
  per configuration of TALOS, against a handful here.)
- The two hands keep a clearance from each other (their links inflated by half of it):
  where they meet at a handover, a joint encoder's bias puts the real hands a few
  millimeters from where the model has them.
- A held object is its convex hull attached to the holding hand; it may touch
  that hand's links (the fingertips hold it).
- Placement checks in the object frame: gripper vs gripper (two grasps at once,
  the handover) and gripper vs object hull with fingertip contact allowed.
"""
from __future__ import annotations

import dataclasses
from typing import Iterable, Sequence

import fcl
import numpy as np
import pinocchio as pin

from regrasp_common.core.robot import HAND_FRAME, disabled_collision_pairs
from regrasp_common.core.robot_model import RobotModel

from regrasp_common.core.urdf_geometry import LinkShape, link_tree, robot_shapes, subtree


def convex(vertices: np.ndarray, faces: np.ndarray | None = None) -> fcl.Convex:
    """fcl convex shape from points (hull computed when faces are not given)."""
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    if faces is None:
        from scipy.spatial import ConvexHull
        hull = ConvexHull(v)
        keep = np.unique(hull.simplices)
        remap = -np.ones(len(v), int)
        remap[keep] = np.arange(len(keep))
        v, faces = v[keep], remap[hull.simplices]
    f = np.asarray(faces, np.int64)
    flat = np.hstack([np.full((len(f), 1), 3), f]).ravel()
    return fcl.Convex(v, len(f), flat)


# Directions of the 26 neighbours of a cube cell: a hull of every vertex moved this far
# along each is the shape grown by about that distance (inscribed 0.86 of it at worst).
_GROW = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                  if (x, y, z) != (0, 0, 0)], float)
_GROW /= np.linalg.norm(_GROW, axis=1, keepdims=True)


def grown(vertices: np.ndarray, distance: float) -> np.ndarray:
    """Each vertex moved `distance` along 26 directions: their hull is the vertices' hull
    grown by `distance` on every side."""
    v = np.asarray(vertices, float).reshape(-1, 3)
    return (v[:, None, :] + distance * _GROW[None]).reshape(-1, 3)


def transform(T: np.ndarray) -> fcl.Transform:
    return fcl.Transform(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def disabled_pairs(srdf: str | None) -> set[frozenset]:
    """The SRDF's disabled collision pairs as unordered link pairs."""
    return {frozenset(p) for p in disabled_collision_pairs(srdf)}


# A piece's box may miss a touching neighbour by rounding: boxes this close (m) are asked of fcl.
_BOX_SLACK = 1e-6


def _boxes_meet(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> np.ndarray:
    """Which boxes of a meet those of b (broadcast over the leading axes; x y z last)."""
    near = (lo_a <= hi_b + _BOX_SLACK) & (lo_b <= hi_a + _BOX_SLACK)
    return near[..., 0] & near[..., 1] & near[..., 2]    # np.all(axis=-1), five times faster


def _all_boxes_meet(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> np.ndarray:
    """(n, m): which of n boxes (lo, hi (n, 3)) meet which of m; _boxes_meet's test by outer
    comparisons per axis (twice as fast as broadcasting over a last axis of 3)."""
    la, ha, lb, hb = lo_a.T, (hi_a + _BOX_SLACK).T, lo_b.T, (hi_b + _BOX_SLACK).T
    meet = np.less_equal.outer(la[0], hb[0]) & np.greater_equal.outer(ha[0], lb[0])
    for k in (1, 2):
        meet &= np.less_equal.outer(la[k], hb[k])
        meet &= np.greater_equal.outer(ha[k], lb[k])
    return meet


def _moved_boxes(T: np.ndarray, center: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of boxes (centers, half extents (n, 3)) moved by T: each holds its moved box."""
    c = center @ T[:3, :3].T + T[:3, 3]
    h = half @ np.abs(T[:3, :3]).T
    return c - h, c + h


def _world_boxes(M: np.ndarray, center: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) in the world of boxes (center, half extents in their frames, (n, 3)) on
    frames at poses M (n, 4, 4): each holds its rotated box."""
    c = np.einsum("nij,nj->ni", M[:, :3, :3], center) + M[:, :3, 3]
    h = np.einsum("nij,nj->ni", np.abs(M[:, :3, :3]), half)
    return c - h, c + h


class Extent:
    """How far a convex body reaches along the 26 directions of _GROW: the planes of a
    26-sided polytope that holds it (its box is the 6 axis planes). A box beyond one of the
    planes cannot touch the body."""

    def __init__(self, vertices: np.ndarray):
        self.reach = (np.asarray(vertices, float).reshape(-1, 3) @ _GROW.T).max(axis=0)

    def apart(self, T: np.ndarray, center: np.ndarray, half: np.ndarray) -> np.ndarray:
        """Which boxes (centers, half extents (n, 3) in a frame at pose T) lie beyond a plane."""
        D = _GROW @ T[:3, :3]                 # the directions in the boxes' frame
        nearest = center @ D.T - half @ np.abs(D).T
        return (nearest > self.reach - _GROW @ T[:3, 3] + _BOX_SLACK).any(axis=1)


class _PlacedPieces:
    """Convex pieces at one pose T (object frame) with their boxes there (lo, hi), from their
    boxes in their own frame (centers, half extents (n, 3)); a piece's fcl object is made
    when first asked for (most pairs are decided by their boxes alone)."""

    __slots__ = ("geoms", "T", "lo", "hi", "_objs", "_tf")

    def __init__(self, geoms: list, T: np.ndarray, center: np.ndarray, half: np.ndarray):
        self.geoms, self.T = geoms, T
        self.lo, self.hi = _moved_boxes(T, center, half)
        self._objs = [None] * len(geoms)
        self._tf = None

    def obj(self, i: int):
        if self._objs[i] is None:
            if self._tf is None:
                self._tf = transform(self.T)
            self._objs[i] = fcl.CollisionObject(self.geoms[i], self._tf)
        return self._objs[i]


_YES_OR_NO = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)   # read, never changed, by fcl


def _collide(o1, o2) -> bool:
    return fcl.collide(o1, o2, _YES_OR_NO, fcl.CollisionResult()) > 0


@dataclasses.dataclass
class Attached:
    """A body rigidly attached to a robot link (e.g. the held object on the hand)."""

    link: str
    geometry: fcl.Convex
    pose_in_link: np.ndarray         # 4x4
    allowed_links: frozenset         # links it may touch
    # (lo, hi) of the body in its own frame: links whose boxes are away from it are not
    # asked of fcl (None: every link is).
    box: tuple | None = None


class _RobotPieces:
    """Convex pieces fixed to robot links, with their boxes in the link frames.

    `place` moves every box to a configuration in one array operation. A piece's fcl
    object is posed only when asked about, and only if the piece moved since it was last
    posed; fcl's answer for a pair is kept while neither piece moves (along a motion one
    arm moves: the other arm's and the torso's pairs are answered once)."""

    def __init__(self, geoms: list, vertices: list[np.ndarray], links: list[str]):
        self.geoms, self.links = geoms, links
        self.objects = [fcl.CollisionObject(g, fcl.Transform()) for g in geoms]
        lo = np.array([np.min(v, axis=0) for v in vertices]).reshape(-1, 3)
        hi = np.array([np.max(v, axis=0) for v in vertices]).reshape(-1, 3)
        self._center, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self.lo, self.hi = lo, hi
        self._M = np.tile(np.eye(4), (len(geoms), 1, 1))   # where the fcl objects are (identity)
        self._posed = [True] * len(geoms)
        # The placement count at which each piece last moved, and fcl's answers per pair
        # (i, j) -> (the two pieces' counts then, collide?).
        self._placed = 0
        self._moved_at = [0] * len(geoms)
        self._answers: dict = {}

    def place(self, M: np.ndarray) -> None:
        """The pieces on their links at poses M (n, 4, 4)."""
        self._placed += 1
        for i in np.flatnonzero(np.any(M != self._M, axis=(1, 2))).tolist():
            self._moved_at[i] = self._placed
            self._posed[i] = False
        self.lo, self.hi = _world_boxes(M, self._center, self._half)
        self._M = M

    def obj(self, i: int) -> fcl.CollisionObject:
        o = self.objects[i]
        if not self._posed[i]:
            o.setRotation(self._M[i, :3, :3])
            o.setTranslation(self._M[i, :3, 3])
            self._posed[i] = True
        return o

    def colliding(self, other: "_RobotPieces", I: np.ndarray, J: np.ndarray, first_only: bool) -> list[tuple[str, str]]:
        """Link pairs that collide among the piece pairs (I of self, J of other): pairs whose
        boxes are apart (along x first, over all pairs; then y and z of those left) are not
        asked of fcl (a box holds its piece)."""
        near = np.flatnonzero((self.lo[:, 0][I] <= other.hi[:, 0][J] + _BOX_SLACK)
                              & (other.lo[:, 0][J] <= self.hi[:, 0][I] + _BOX_SLACK))
        I, J = I[near], J[near]
        meet = _boxes_meet(self.lo[I], self.hi[I], other.lo[J], other.hi[J])
        found = []
        for i, j in zip(I[meet].tolist(), J[meet].tolist()):
            when = (self._moved_at[i], other._moved_at[j])
            known = self._answers.get((i, j))
            if known is not None and known[0] == when:
                hit = known[1]
            else:
                hit = _collide(self.obj(i), other.obj(j))
                self._answers[(i, j)] = (when, hit)
            if hit:
                found.append(tuple(sorted((self.links[i], other.links[j]))))
                if first_only:
                    break
        return found


class CollisionModel:
    """Self collision and held-object collision of the robot at a configuration."""

    def __init__(self, robot: RobotModel, srdf: str | None = None,
                 shapes: list[LinkShape] | None = None, hand_clearance: float = 0.0):
        self.robot = robot
        if not hand_clearance >= 0.0:
            raise ValueError(f"hand_clearance {hand_clearance} must be >= 0")
        self.hand_clearance = float(hand_clearance)
        shapes = robot_shapes(robot.urdf) if shapes is None else shapes
        full = robot.full_model
        # Own data: the configuration cache below must not be invalidated by others' FK.
        self.data = full.createData()
        self.links: list[str] = []
        self.geoms: list[fcl.Convex] = []
        self._frame_ids: list[int] = []
        vertices = []
        for s in shapes:
            if not full.existFrame(s.link):
                continue
            vertices.append(s.vertices)
            self.geoms.append(convex(s.vertices, s.faces))
            self.links.append(s.link)
            self._frame_ids.append(full.getFrameId(s.link))
        self._pieces = _RobotPieces(self.geoms, vertices, self.links)
        # Pieces share link frames (100 pieces on 52 links): each frame's pose is read once.
        frames, self._frame_of_piece = np.unique(self._frame_ids, return_inverse=True)
        self._frames = frames.tolist()
        parent, children = link_tree(robot.urdf)
        self.allowed = disabled_pairs(srdf) | {frozenset((c, p)) for c, p in parent.items()}
        # The links of one gripper (its finger linkage, driven by one joint) never collide
        # with each other: closed on nothing the fingers interleave by design (-0.96 rad),
        # which the SRDF does not list, and every configuration would be "in collision".
        self._hand_links = [set(subtree(children, frame)) if (frame in parent or frame in children) else set()
                            for frame in HAND_FRAME.values()]
        for grip in self._hand_links:
            self.allowed |= {frozenset((a, b)) for a in grip for b in grip if a != b}
        n = len(self.links)
        self._pairs = self._unallowed(self.links, self.links, lambda i, j: i < j)
        self._allowed_masks: dict[frozenset, np.ndarray] = {}
        self._q = None   # the configuration the pieces are placed at
        self._by_configuration: dict = {}   # (q bytes, first_only, hands_apart) -> self_collisions' pairs
        # Each hand's links inflated by half the clearance, tested against the other hand's.
        self._hands: list[tuple[_RobotPieces, np.ndarray]] = []   # (pieces, their index in self.links)
        if self.hand_clearance > 0:
            for grip in self._hand_links:
                members = [i for i in range(n) if self.links[i] in grip]
                if members:
                    big = [grown(vertices[i], 0.5 * self.hand_clearance) for i in members]
                    pieces = _RobotPieces([convex(v) for v in big], big, [self.links[i] for i in members])
                    self._hands.append((pieces, np.array(members)))
            if len(self._hands) == 2:
                self._hand_pairs = self._unallowed(self._hands[0][0].links, self._hands[1][0].links,
                                                   lambda i, j: True)
            # Hands farther apart than twice their reach (from the hand frame to the farthest
            # point of a link, at the neutral opening, plus 2 cm for any other opening) cannot
            # meet: most path samples skip the narrow phase.
            self._hand_ids = [full.getFrameId(frame) for frame in HAND_FRAME.values()]
            self.set_configuration(robot.neutral())
            reach = 0.0
            for hid, grip in zip(self._hand_ids, self._hand_links):
                Hi = self.data.oMf[hid].inverse()
                for v, l, f in zip(vertices, self.links, self._frame_ids):
                    if l in grip:
                        M = (Hi * self.data.oMf[f]).homogeneous
                        reach = max(reach, float(np.linalg.norm(v @ M[:3, :3].T + M[:3, 3], axis=1).max()))
            self._hand_reach = reach + 0.02
        self._hull_cache: dict = {}

    def _unallowed(self, links_a: list[str], links_b: list[str], keep) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays (I, J) of the piece pairs (links_a[i], links_b[j]) that may not touch."""
        pairs = [(i, j) for i, a in enumerate(links_a) for j, b in enumerate(links_b)
                 if keep(i, j) and not self.is_allowed(a, b)]
        I, J = np.array(pairs, int).reshape(-1, 2).T
        return I, J

    # -- configuration ---------------------------------------------------------------
    def link_poses(self, q: np.ndarray) -> list[np.ndarray]:
        full = self.robot.full_model
        data = full.createData()
        pin.framesForwardKinematics(full, data, self.robot.full_configuration(q))
        return [data.oMf[f].homogeneous for f in self._frame_ids]

    def set_configuration(self, q: np.ndarray) -> None:
        q = np.asarray(q, float)
        if self._q is not None and np.array_equal(q, self._q):
            return
        full, data = self.robot.full_model, self.data
        pin.framesForwardKinematics(full, data, self.robot.full_configuration(q))
        oMf = data.oMf
        M = np.array([oMf[f].homogeneous for f in self._frames])[self._frame_of_piece]
        self._pieces.place(M)
        self._M, self._hands_placed = M, False
        self._q = q.copy()

    def _grown_hands(self) -> tuple[_RobotPieces, _RobotPieces]:
        """The two hands' grown pieces at the configuration (placed when first asked: most
        configurations have the hands far apart)."""
        if not self._hands_placed:
            for pieces, members in self._hands:
                pieces.place(self._M[members])
            self._hands_placed = True
        return self._hands[0][0], self._hands[1][0]

    def is_allowed(self, a: str, b: str) -> bool:
        return a == b or frozenset((a, b)) in self.allowed

    # -- queries -----------------------------------------------------------------------
    def self_collisions(self, q: np.ndarray, first_only: bool = False,
                        hands_apart: bool = True) -> list[tuple[str, str]]:
        """Colliding link pairs (not allowed by the SRDF) at q; with `hands_apart`, the two
        hands closer than the hand clearance count too. `first_only`: stop at the first pair
        found (which one is then left to the search order)."""
        q = np.asarray(q, float)
        # Motions are checked sample by sample, and their ends are configurations already
        # checked (the posture a motion starts from, the backed-off posture just found):
        # four in ten calls of a plan_next_grasp ask about a configuration asked before.
        key = (q.tobytes(), first_only, hands_apart)
        known = self._by_configuration.get(key)
        if known is not None:
            return list(known)
        self.set_configuration(q)
        found = self._pieces.colliding(self._pieces, *self._pairs, first_only)
        if hands_apart and len(self._hands) == 2 and not (first_only and found) and self._hands_near():
            left, right = self._grown_hands()
            found += left.colliding(right, *self._hand_pairs, first_only)
        found = sorted(set(found))
        if len(self._by_configuration) >= 4096:
            self._by_configuration.clear()
        self._by_configuration[key] = tuple(found)
        return found

    def _hands_near(self) -> bool:
        a, b = (self.data.oMf[h].translation for h in self._hand_ids)
        return float(np.linalg.norm(a - b)) < 2.0 * self._hand_reach + self.hand_clearance

    def self_collisions_brute_force(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Every pair tested directly (reference for the broad phase)."""
        self.set_configuration(q)
        found = set()
        n = len(self.links)
        for i in range(n):
            for j in range(i + 1, n):
                a, b = self.links[i], self.links[j]
                if not self.is_allowed(a, b) and _collide(self._pieces.obj(i), self._pieces.obj(j)):
                    found.add(tuple(sorted((a, b))))
        if len(self._hands) == 2:
            A, B = self._grown_hands()
            for i, a in enumerate(A.links):
                for j, b in enumerate(B.links):
                    if not self.is_allowed(a, b) and _collide(A.obj(i), B.obj(j)):
                        found.add(tuple(sorted((a, b))))
        return sorted(found)

    def hand_distance(self, q: np.ndarray) -> float:
        """Smallest distance (m) between the two hands' links at q (0 when they touch)."""
        self.set_configuration(q)
        sides = [[self._pieces.obj(i) for i, l in enumerate(self.links) if l in hand] for hand in self._hand_links]
        best = np.inf
        req = fcl.DistanceRequest()
        for oa in sides[0]:
            for ob in sides[1]:
                best = min(best, max(fcl.distance(oa, ob, req, fcl.DistanceResult()), 0.0))
        return float(best)

    def attach(self, link: str, vertices: np.ndarray, allowed_links: Iterable[str],
               pose_in_link: np.ndarray | None = None) -> Attached:
        """Attach the convex hull of `vertices` (given in its own frame, placed at
        `pose_in_link` in the link frame); hulls are cached, one per point set."""
        v = np.ascontiguousarray(vertices, dtype=np.float64)
        key = (v.shape, hash(v.tobytes()))
        cached = self._hull_cache.get(key)
        if cached is None:
            if len(self._hull_cache) > 64:
                self._hull_cache.clear()
            v = v.reshape(-1, 3)
            cached = self._hull_cache[key] = (convex(v), (v.min(axis=0), v.max(axis=0)))
        geom, box = cached
        return self.attach_geometry(link, geom, allowed_links, pose_in_link, box=box)

    @staticmethod
    def attach_geometry(link: str, geometry, allowed_links: Iterable[str],
                        pose_in_link: np.ndarray | None = None, box: tuple | None = None) -> Attached:
        """Attach any fcl geometry (a non-convex skin of the object, say); `box`: its (lo, hi)
        in its own frame, when known."""
        T = np.eye(4) if pose_in_link is None else np.asarray(pose_in_link, float)
        return Attached(link, geometry, T, frozenset(allowed_links) | {link}, box)

    def attached_collisions(self, q: np.ndarray, attached: Sequence[Attached]) -> list[tuple[str, str]]:
        """Links hit by attached bodies (held object) at q: the first one found per body."""
        self.set_configuration(q)
        full, data, pieces = self.robot.full_model, self.data, self._pieces
        found = []
        for at in attached:
            T = data.oMf[full.getFrameId(at.link)].homogeneous @ at.pose_in_link
            asked = self._not_allowed_for(at.allowed_links)
            if at.box is not None:
                lo, hi = (np.asarray(b, float).reshape(1, 3) for b in at.box)
                lo, hi = _moved_boxes(T, 0.5 * (lo + hi), 0.5 * (hi - lo))
                asked = asked & _boxes_meet(pieces.lo, pieces.hi, lo, hi)
            obj = None
            for i in np.flatnonzero(asked).tolist():
                obj = obj or fcl.CollisionObject(at.geometry, transform(T))
                if _collide(obj, pieces.obj(i)):
                    found.append(("attached:" + at.link, self.links[i]))
                    break
        return found

    def _not_allowed_for(self, allowed_links: frozenset) -> np.ndarray:
        """Which pieces a body allowed to touch `allowed_links` may not touch (a few sets
        per planner: kept)."""
        mask = self._allowed_masks.get(allowed_links)
        if mask is None:
            if len(self._allowed_masks) > 64:
                self._allowed_masks.clear()
            mask = self._allowed_masks[allowed_links] = np.array([l not in allowed_links for l in self.links])
        return mask

    def in_collision(self, q: np.ndarray, attached: Sequence[Attached] = (), hands_apart: bool = True) -> bool:
        if self.self_collisions(q, first_only=True, hands_apart=hands_apart):
            return True
        return bool(attached) and bool(self.attached_collisions(q, attached))


class PlacementChecker:
    """Gripper placements on the object (object frame), no robot configuration needed.

    Pieces per (arm, grasp) are cached: the graph compares every pair of grasps.
    """

    def __init__(self, grippers: dict):
        self.grippers = grippers
        self._pieces: dict = {}
        self._first: dict = {}   # arm -> (piece, convex) of the first opening built
        self._body, self._body_obj = None, None   # the last body asked about, and its fcl object

    def _hand(self, arm: str, width: float, clearance: float = 0.0):
        """The pieces' convexes, which are fingertips (n,), and their boxes (centers, half
        extents (n, 3)), hand frame."""
        gm = self.grippers[arm]
        # Hand geometry per 0.5 mm of opening (rounded up: never narrower than asked).
        key = (arm, int(np.ceil((width + clearance) * 2000 - 1e-9)))
        if key not in self._pieces:
            g = gm.position_for_width(min(key[1] / 2000.0, gm.max_width))
            pieces = gm.pieces(g)
            lo = np.array([p.vertices.min(axis=0) for p in pieces])
            hi = np.array([p.vertices.max(axis=0) for p in pieces])
            geoms = [self._convex(arm, i, p) for i, p in enumerate(pieces)]
            self._first.setdefault(arm, list(zip(pieces, geoms)))
            self._pieces[key] = (geoms, np.array([p.fingertip for p in pieces], bool), 0.5 * (lo + hi),
                                 0.5 * (hi - lo))
        return self._pieces[key]

    def _convex(self, arm: str, i: int, piece) -> fcl.Convex:
        """Piece i's convex: the one of the first opening built when the piece is where it was
        then (palm, wrist: a third of the hand's vertices; python-fcl builds a convex at ~5 us
        a vertex)."""
        first = self._first.get(arm, ())
        if i < len(first):
            p, geom = first[i]
            if p.vertices.shape == piece.vertices.shape and p.vertices.tobytes() == piece.vertices.tobytes() \
                    and np.array_equal(p.faces, piece.faces):
                return geom
        return convex(piece.vertices, piece.faces)

    def hand_objects(self, arm: str, pose: np.ndarray, width: float, clearance: float = 0.0) -> "_PlacedPieces":
        """The hand at a grasp pose (object frame), fingers at width+clearance: its pieces'
        convexes and boxes."""
        geoms, _, center, half = self._hand(arm, width, clearance)
        return _PlacedPieces(geoms, np.asarray(pose, float), center, half)

    @staticmethod
    def _pieces_collide(A: "_PlacedPieces", B: "_PlacedPieces") -> bool:
        """Any piece of A in any of B; pairs whose boxes are apart are not asked of fcl (a box
        holds its piece, so the answer is the same)."""
        I, J = np.nonzero(_all_boxes_meet(A.lo, A.hi, B.lo, B.hi))
        return any(_collide(A.obj(i), B.obj(j)) for i, j in zip(I.tolist(), J.tolist()))

    def grippers_collide(self, arm_a: str, pose_a: np.ndarray, width_a: float,
                         arm_b: str, pose_b: np.ndarray, width_b: float) -> bool:
        """Do two hands at their grasps on the object overlap in space? (Algorithm 2's
        "collide", and the handover's placement compatibility.)"""
        A = self.hand_objects(arm_a, pose_a, width_a)
        B = self.hand_objects(arm_b, pose_b, width_b)
        return self._pieces_collide(A, B)

    def fingertips_in_object(self, arm: str, pose: np.ndarray, width: float, hull: fcl.Convex) -> bool:
        """Does a fingertip of the hand (closed at width) enter the hull? (Its twin below
        checks everything but the fingertips.)"""
        return self._pieces_in(arm, pose, width, 0.0, hull, fingertips=True)

    def gripper_hits_object(self, arm: str, pose: np.ndarray, width: float, hull: fcl.Convex,
                            clearance: float = 0.0, extent: Extent | None = None) -> bool:
        """Does the hand (other than its fingertips, which hold the object) enter the hull?
        `extent`: the hull's, when known (pieces beyond it are not asked of fcl)."""
        return self._pieces_in(arm, pose, width, clearance, hull, fingertips=False, extent=extent)

    def _pieces_in(self, arm: str, pose: np.ndarray, width: float, clearance: float, body,
                   fingertips: bool, extent: Extent | None = None) -> bool:
        """Does a fingertip (or any other piece) of the hand enter `body` (object frame)?"""
        geoms, tips, center, half = self._hand(arm, width, clearance)
        T = np.asarray(pose, float)
        asked = tips if fingertips else ~tips
        if extent is not None:
            asked = asked & ~extent.apart(T, center, half)
        if self._body is not body:      # grasp sampling asks about one body many times
            self._body, self._body_obj = body, fcl.CollisionObject(body, fcl.Transform())
        tf = transform(T)
        return any(_collide(fcl.CollisionObject(geoms[i], tf), self._body_obj) for i in np.flatnonzero(asked).tolist())
