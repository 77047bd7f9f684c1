"""The planner's one collision layer (python-fcl).

- Robot links: convex hulls of the URDF collision elements, posed by the full
  Pinocchio model (finger mimic joints follow the gripper joint), kept in a
  broad-phase manager (dynamic AABB tree).
- Allowed pairs: the SRDF's disabled pairs plus parent/child links.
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


def inflated_convex(vertices: np.ndarray, distance: float) -> fcl.Convex:
    """The convex hull of `vertices` grown by `distance` on every side (each vertex moved
    along 26 directions)."""
    v = np.asarray(vertices, float).reshape(-1, 3)
    return convex((v[:, None, :] + distance * _GROW[None]).reshape(-1, 3))


def transform(T: np.ndarray) -> fcl.Transform:
    return fcl.Transform(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def disabled_pairs(srdf: str | None) -> set[frozenset]:
    """The SRDF's disabled collision pairs as unordered link pairs."""
    return {frozenset(p) for p in disabled_collision_pairs(srdf)}


# A piece's box may miss a touching neighbour by rounding: boxes this close (m) are asked of fcl.
_BOX_SLACK = 1e-6
_NO_BOX = (np.full(3, -np.inf), np.full(3, np.inf))


def _box_corners(vertices: np.ndarray) -> np.ndarray:
    """The 8 corners of the vertices' axis-aligned box (moved with a pose, they bound the piece)."""
    lo, hi = np.asarray(vertices, float).min(axis=0), np.asarray(vertices, float).max(axis=0)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


class _PlacedPieces:
    """Convex pieces at one pose with their boxes (n, 3); a piece's fcl object is made when
    first asked for (most pairs are decided by their boxes alone)."""

    __slots__ = ("geoms", "tips", "lo", "hi", "T", "_objs")

    def __init__(self, geoms: list, tips: np.ndarray, lo: np.ndarray, hi: np.ndarray, T: np.ndarray):
        self.geoms, self.tips, self.lo, self.hi, self.T = geoms, tips, lo, hi, T
        self._objs = [None] * len(geoms)

    def obj(self, i: int):
        if self._objs[i] is None:
            self._objs[i] = fcl.CollisionObject(self.geoms[i], transform(self.T))
        return self._objs[i]


def _collide(o1, o2) -> bool:
    req = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
    return fcl.collide(o1, o2, req, fcl.CollisionResult()) > 0


@dataclasses.dataclass
class Attached:
    """A body rigidly attached to a robot link (e.g. the held object on the hand)."""

    link: str
    geometry: fcl.Convex
    pose_in_link: np.ndarray         # 4x4
    allowed_links: frozenset         # links it may touch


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
        self.objects: list[fcl.CollisionObject] = []
        self.geoms: list[fcl.Convex] = []
        self._frame_ids: list[int] = []
        vertices = []
        for s in shapes:
            if not full.existFrame(s.link):
                continue
            vertices.append(s.vertices)
            g = convex(s.vertices, s.faces)
            self.geoms.append(g)
            self.objects.append(fcl.CollisionObject(g, fcl.Transform()))
            self.links.append(s.link)
            self._frame_ids.append(full.getFrameId(s.link))
        self._link_of_geom = {id(g): l for g, l in zip(self.geoms, self.links)}
        parent, children = link_tree(robot.urdf)
        self.allowed = disabled_pairs(srdf) | {frozenset((c, p)) for c, p in parent.items()}
        # The links of one gripper (its finger linkage, driven by one joint) never collide
        # with each other: closed on nothing the fingers interleave by design (-0.96 rad),
        # which the SRDF does not list, and every configuration would be "in collision".
        self._hand_links = [set(subtree(children, frame)) if (frame in parent or frame in children) else set()
                            for frame in HAND_FRAME.values()]
        for grip in self._hand_links:
            self.allowed |= {frozenset((a, b)) for a in grip for b in grip if a != b}
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self.objects)
        self.manager.setup()
        self._q = None   # the configuration the objects are posed at
        # Each hand's links inflated by half the clearance, one broad phase per hand: the
        # two are tested against each other only.
        self._hands: list[tuple[fcl.DynamicAABBTreeCollisionManager, list]] = []
        if self.hand_clearance > 0:
            for grip in self._hand_links:
                members = []
                for v, link, f in zip(vertices, self.links, self._frame_ids):
                    if link in grip:
                        big = inflated_convex(v, 0.5 * self.hand_clearance)
                        self._link_of_geom[id(big)] = link
                        members.append((fcl.CollisionObject(big, fcl.Transform()), f, big))
                if members:
                    m = fcl.DynamicAABBTreeCollisionManager()
                    m.registerObjects([o for o, _, _ in members])
                    m.setup()
                    self._hands.append((m, members))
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
        for o, f in zip(self.objects, self._frame_ids):
            M = data.oMf[f]
            o.setRotation(M.rotation)
            o.setTranslation(M.translation)
        self.manager.update()
        for m, members in self._hands:
            for o, f, _ in members:
                M = data.oMf[f]
                o.setRotation(M.rotation)
                o.setTranslation(M.translation)
            m.update()
        self._q = q.copy()

    def is_allowed(self, a: str, b: str) -> bool:
        return a == b or frozenset((a, b)) in self.allowed

    # -- queries -----------------------------------------------------------------------
    def self_collisions(self, q: np.ndarray, first_only: bool = False,
                        hands_apart: bool = True) -> list[tuple[str, str]]:
        """Colliding link pairs (not allowed by the SRDF) at q, via the broad phase; with
        `hands_apart`, the two hands closer than the hand clearance count too."""
        self.set_configuration(q)
        found: list[tuple[str, str]] = []
        req = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)

        def cb(o1, o2, cdata):
            res = fcl.CollisionResult()
            if fcl.collide(o1, o2, req, res) > 0 and res.contacts:
                c = res.contacts[0]
                a, b = self._link_of_geom.get(id(c.o1)), self._link_of_geom.get(id(c.o2))
                if a is not None and b is not None and not self.is_allowed(a, b):
                    found.append(tuple(sorted((a, b))))
                    return first_only
            return False

        self.manager.collide(fcl.CollisionData(), cb)
        if hands_apart and len(self._hands) == 2 and not (first_only and found) and self._hands_near():
            self._hands[0][0].collide(self._hands[1][0], fcl.CollisionData(), cb)
        return sorted(set(found))

    def _hands_near(self) -> bool:
        a, b = (self.data.oMf[h].translation for h in self._hand_ids)
        return float(np.linalg.norm(a - b)) < 2.0 * self._hand_reach + self.hand_clearance

    def self_collisions_brute_force(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Every pair tested directly (reference for the broad phase)."""
        self.set_configuration(q)
        found = set()
        n = len(self.objects)
        for i in range(n):
            for j in range(i + 1, n):
                a, b = self.links[i], self.links[j]
                if not self.is_allowed(a, b) and _collide(self.objects[i], self.objects[j]):
                    found.add(tuple(sorted((a, b))))
        if len(self._hands) == 2:
            for oa, _, ga in self._hands[0][1]:
                for ob, _, gb in self._hands[1][1]:
                    a, b = self._link_of_geom[id(ga)], self._link_of_geom[id(gb)]
                    if not self.is_allowed(a, b) and _collide(oa, ob):
                        found.add(tuple(sorted((a, b))))
        return sorted(found)

    def hand_distance(self, q: np.ndarray) -> float:
        """Smallest distance (m) between the two hands' links at q (0 when they touch)."""
        self.set_configuration(q)
        sides = [[(o, l) for o, l in zip(self.objects, self.links) if l in hand] for hand in self._hand_links]
        best = np.inf
        req = fcl.DistanceRequest()
        for oa, _ in sides[0]:
            for ob, _ in sides[1]:
                best = min(best, max(fcl.distance(oa, ob, req, fcl.DistanceResult()), 0.0))
        return float(best)

    def attach(self, link: str, vertices: np.ndarray, allowed_links: Iterable[str],
               pose_in_link: np.ndarray | None = None) -> Attached:
        """Attach the convex hull of `vertices` (given in its own frame, placed at
        `pose_in_link` in the link frame); hulls are cached, one per point set."""
        v = np.ascontiguousarray(vertices, dtype=np.float64)
        key = (v.shape, hash(v.tobytes()))
        geom = self._hull_cache.get(key)
        if geom is None:
            geom = convex(v)
            if len(self._hull_cache) > 64:
                self._hull_cache.clear()
            self._hull_cache[key] = geom
        return self.attach_geometry(link, geom, allowed_links, pose_in_link)

    @staticmethod
    def attach_geometry(link: str, geometry, allowed_links: Iterable[str],
                        pose_in_link: np.ndarray | None = None) -> Attached:
        """Attach any fcl geometry (a non-convex skin of the object, say)."""
        T = np.eye(4) if pose_in_link is None else np.asarray(pose_in_link, float)
        return Attached(link, geometry, T, frozenset(allowed_links) | {link})

    def attached_collisions(self, q: np.ndarray, attached: Sequence[Attached]) -> list[tuple[str, str]]:
        """Links hit by attached bodies (held object) at q."""
        self.set_configuration(q)
        full, data = self.robot.full_model, self.data
        found = []
        for at in attached:
            T = data.oMf[full.getFrameId(at.link)].homogeneous @ at.pose_in_link
            obj = fcl.CollisionObject(at.geometry, transform(T))
            hits = []
            req = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)

            def cb(o1, o2, cdata, at=at, hits=hits):
                res = fcl.CollisionResult()
                if fcl.collide(o1, o2, req, res) > 0 and res.contacts:
                    c = res.contacts[0]
                    name = self._link_of_geom.get(id(c.o1)) or self._link_of_geom.get(id(c.o2))
                    if name is not None and name not in at.allowed_links:
                        hits.append(name)
                        return True
                return False

            self.manager.collide(obj, fcl.CollisionData(), cb)
            found.extend(("attached:" + at.link, h) for h in hits)
        return found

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

    def _hand(self, arm: str, width: float, clearance: float = 0.0):
        """The pieces' convexes, which are fingertips (n,), and their box corners (n, 8, 3),
        hand frame."""
        gm = self.grippers[arm]
        # Hand geometry per 0.5 mm of opening (rounded up: never narrower than asked).
        key = (arm, int(np.ceil((width + clearance) * 2000 - 1e-9)))
        if key not in self._pieces:
            g = gm.position_for_width(min(key[1] / 2000.0, gm.max_width))
            pieces = gm.pieces(g)
            self._pieces[key] = ([convex(p.vertices, p.faces) for p in pieces],
                                 np.array([p.fingertip for p in pieces], bool),
                                 np.array([_box_corners(p.vertices) for p in pieces]))
        return self._pieces[key]

    def hand_objects(self, arm: str, pose: np.ndarray, width: float, clearance: float = 0.0) -> "_PlacedPieces":
        """The hand at a grasp pose (object frame), fingers at width+clearance: its pieces'
        convexes, which are fingertips, and their axis-aligned boxes in the object frame."""
        geoms, tips, corners = self._hand(arm, width, clearance)
        T = np.asarray(pose, float)
        c = corners @ T[:3, :3].T + T[:3, 3]
        return _PlacedPieces(geoms, tips, c.min(axis=1), c.max(axis=1), T)

    @staticmethod
    def _pieces_collide(A: "_PlacedPieces", B: "_PlacedPieces", skip_fingertips_of_a: bool = False) -> bool:
        """Any piece of A in any of B; pairs whose boxes are apart are not asked of fcl (a box
        holds its piece, so the answer is the same)."""
        meet = (np.all(A.lo[:, None] <= B.hi[None] + _BOX_SLACK, axis=2)
                & np.all(B.lo[None] <= A.hi[:, None] + _BOX_SLACK, axis=2))
        if skip_fingertips_of_a:
            meet &= ~A.tips[:, None]
        return any(_collide(A.obj(i), B.obj(j)) for i, j in zip(*np.nonzero(meet)))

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
        obj = fcl.CollisionObject(hull, fcl.Transform())
        A = self.hand_objects(arm, pose, width)
        return any(_collide(A.obj(i), obj) for i in np.flatnonzero(A.tips))

    def gripper_hits_object(self, arm: str, pose: np.ndarray, width: float, hull: fcl.Convex,
                            clearance: float = 0.0, box: tuple | None = None) -> bool:
        """Does the hand (other than its fingertips, which hold the object) enter the hull?
        `box`: the hull's (lo, hi) corners, when known (pieces away from it are skipped)."""
        lo, hi = box if box is not None else _NO_BOX
        obj = _PlacedPieces([hull], np.zeros(1, bool), np.asarray(lo, float)[None], np.asarray(hi, float)[None],
                            np.eye(4))
        A = self.hand_objects(arm, pose, width, clearance)
        return self._pieces_collide(A, obj, skip_fingertips_of_a=True)
