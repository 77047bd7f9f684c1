"""The planner's two services as plain Python: plan the views of the current
grasp, and plan the next grasp (candidates -> observation graph -> selector ->
handover plans). The ROS node and the Table I benchmark both call this.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Sequence

import numpy as np

from regrasp_common.core.kinematics import Kinematics
from regrasp_common.core.robot import ARM_JOINTS, HEAD_JOINTS, PARKED
from regrasp_common.core.robot_model import RobotModel

from regrasp_common.core.gripper import gripper_models
from regrasp_common.core.urdf_geometry import robot_shapes

from .budget import HARD_STOP
from .collision import CollisionModel, PlacementChecker, convex
from .grasps import GraspError, Hull, grasp_candidates
from .graph import ARMS, GraphBuilder, Node, ObservationGraph, other_arm
from .handover_motion import HandoverMotionPlanner, HandoverPlanData
from .model_cleaning import clean_model, inside_pieces
from .stability import GRAVITY, GripModel, com_estimate, hold_margin, hull_volume
from .selectors import HeldGrasp, SelectionContext, UnknownSelector, make_selector
from .view_sphere import NodeViews, ViewPlanner
from .visibility import OcclusionScene, hand_meshes
from .wall_grasps import WALL_DEPTH, is_wall_grasp, skin, wall_grasp_candidates

# Default posture of an idle arm: elbow bent, upper arm away from the hips (joint
# angles, not lengths; the hanging neutral posture touches the thighs).
DEFAULT_REST = {"arm_left_2_joint": 0.35, "arm_left_4_joint": -1.3,
                "arm_right_2_joint": -0.35, "arm_right_4_joint": -1.3}


@dataclasses.dataclass
class PlannerConfig:
    view_min_distance: float = 0.5
    view_max_distance: float = 0.9
    view_restarts: int = 2
    view_max_iterations: int = 60
    max_candidates: int = 40
    grasp_samples: int = 400
    approaches: int = 8
    friction: float = 0.4
    # Grasps across a wall, a fingertip inside the hull (a bowl's rim), ranked with the
    # hull's: samples tried and most kept per call (0 = none).
    wall_grasp_tries: int = 1000
    wall_grasp_max: int = 20
    # How much deeper than the pad centers (m) a grasp's contacts are tried first, deepest
    # collision-free kept: more of the object between the fingers holds better, and less of
    # its bulk is left past the contact line to pivot it out of the fingers.
    grasp_depths: tuple = (0.02, 0.01, 0.0)
    # The stability model's hold margin (core/stability.py: how many times over, less one, a
    # grasp carries the object's weight in its worst orientation). Grasps below
    # min_hold_margin are refused (with a measured weight; without one only grasps whose
    # pads touch nothing are); grasps at or above firm_hold_margin count as firm and go in
    # the selector's order, the others after them, steadiest first. The spare of a firm
    # grasp is for what the quasi-static model leaves out: the tour's accelerations and the
    # release's jolt. The floor is above 0 because the model overrates what the sim's soft
    # pads carry: on the corpus (hold_benchmark) grasps of nominal margin 0-0.5 held 2 of 14,
    # 0.5-1 held 16 of 25.
    min_hold_margin: float = 0.5
    firm_hold_margin: float = 1.0
    # Density (kg/m^3) that turns the model's hull volume into a weight when none was
    # measured (a hull over-counts a hollow object: it only orders grasps then).
    assumed_density: float = 550.0
    approach_distance: float = 0.08
    # Clearance (m) the two hands keep from each other at the handover posture and along the
    # taker's motions and closing (the giver's way out is driven with contact allowed): joint
    # encoder bias puts the real hands a few millimeters off the model's, so plans that
    # bring them within that of each other collide.
    hand_clearance: float = 0.004
    handover_restarts: int = 2
    handover_center_tolerance: float = 0.08
    min_model_points: int = 30
    # Handover motions are planned for the ranked grasps in order until max_plans have them,
    # or, once one has, until this many more in a row have none (the alternatives matter
    # when a grasp fails; ones far down the ranking rarely do better).
    alternative_tries: int = 4
    # Seconds after which the search stops once it has a plan; every search stops at
    # HARD_STOP times it, which must end before the executive stops waiting (its
    # planning_timeout, checked when a session starts).
    time_budget: float = 25.0
    full_graph: bool = False
    default_selector: str = "paper"


@dataclasses.dataclass
class NextGraspResult:
    success: bool
    message: str
    plans: list[HandoverPlanData]
    graph: ObservationGraph | None
    current_index: int = 0
    seconds: float = 0.0
    reachable_views: dict = dataclasses.field(default_factory=dict)   # node index -> view count
    # The selector's estimate of the update ratio the chosen grasp will bring (-1: it
    # makes none); lets Algorithm 1 finish without a re-grasp that cannot add anything.
    predicted_update_ratio: float = -1.0
    predicted_unseen_fraction: float = -1.0   # share of the hull surface still to see (-1: no estimate)


@dataclasses.dataclass
class _Call:
    """What the stages of one plan_next_grasp call share (the held width, the center of mass,
    the toured views' visibility, whether the holding hand reaches inside the hull): state of
    the call, not of the planner -- nothing of it is left behind for the next call."""

    held_width: float
    com: tuple | None = None                 # (estimate, error bound), object frame
    toured_see: dict = dataclasses.field(default_factory=dict)
    holds_wall: bool | None = None


def _unseen(selector) -> float:
    """The selector's estimate of the hull surface still to see after its last rank (-1: none)."""
    return float(getattr(selector, "predicted_unseen_fraction", -1.0))


class PlannerInputError(ValueError):
    """A request the planner cannot serve (message says why)."""


def firm_first(ranked: list[int], nodes, firm: float) -> list[int]:
    """The planner's order: grasps whose hold margin reaches `firm` in the selector's order
    (what they would see decides among grasps that hold), then the others steadiest first."""
    def key(i: int):
        h = nodes[i].hold
        m = h.margin if h is not None else -np.inf
        return (0, 0.0) if m >= firm else (1, -m)
    return sorted(ranked, key=key)


def valid_pose(T: np.ndarray) -> bool:
    T = np.asarray(T, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[:3, :3]
    return bool(np.allclose(R.T @ R, np.eye(3), atol=1e-3) and np.linalg.det(R) > 0)


class Planner:
    """Everything the planner knows about the robot, built once from the URDF."""

    FIRST_ID = 1000
    def __init__(self, urdf: str, srdf: str | None = None, config: PlannerConfig | None = None):
        self.config = config or PlannerConfig()
        c = self.config
        self.robot = RobotModel(urdf)
        shapes = robot_shapes(urdf)
        self.grippers = gripper_models(self.robot)
        self.kin = Kinematics(self.robot)
        self.collision = CollisionModel(self.robot, srdf, shapes=shapes, hand_clearance=c.hand_clearance)
        self.placement = PlacementChecker(self.grippers)
        self.views = ViewPlanner(self.kin, self.collision, self.grippers, c.view_min_distance,
                                 c.view_max_distance, c.view_restarts, c.view_max_iterations)
        self.q_rest = self.robot.configuration(list(DEFAULT_REST), list(DEFAULT_REST.values()))
        self.builder = GraphBuilder(self.kin, self.collision, self.grippers, self.placement, self.q_rest,
                                    restarts=c.handover_restarts,
                                    center_tolerance=c.handover_center_tolerance)
        self.view_joint_names = self.views.joint_names
        self.handover_joint_names = list(ARM_JOINTS["left"]) + list(ARM_JOINTS["right"]) + list(HEAD_JOINTS)
        self.handovers = HandoverMotionPlanner(self.robot, self.kin, self.collision, self.grippers,
                                               self.handover_joint_names, c.approach_distance)
        # Grasp ids this planner issued (candidate id -> pose): ids from FIRST_ID on are ours.
        self._issued: dict[int, np.ndarray] = {}
        self._clean_cache: dict = {}
        self._last_call: tuple[int, list[HeldGrasp]] = (self.FIRST_ID, [])   # (first id issued, history)
        # Camera positions (object frame) of the views plan_views gave each grasp: the views
        # its tour took (grasp key -> array); planned again for a grasp not asked about.
        self._toured: dict = {}
        self._next_id = self.FIRST_ID
        self._grip_model: GripModel | None = None

    # -- helpers --------------------------------------------------------------------------
    def _within_limits(self, q) -> np.ndarray:
        """A measured configuration clipped into the joint limits: every posture we return
        starts from this one (RobotModel.clipped)."""
        return self.robot.clipped(q)

    def rest_configuration(self) -> np.ndarray:
        return self.q_rest.copy()

    def grasp_width(self, g: HeldGrasp) -> float:
        gm = self.grippers[g.arm]
        return float(g.width) if g.width and g.width > 0 else gm.max_width

    def cleaned(self, points: np.ndarray, g: HeldGrasp, history: list[HeldGrasp] = ()) -> np.ndarray:
        """clean_model, cached per (cloud, grasps): both services ask for the same cloud.

        Points inside the hands of earlier grasps (`history`) go too: the model keeps the
        self-filter leftovers of every hand that held the object, at that hand's placement
        in the object frame, and they blow the hull up as the model grows (wider, fewer
        and worse grasp candidates after each handover, then none)."""
        pts = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3))
        hands = [g] + [h for h in history
                       if not (h.arm == g.arm and np.allclose(h.pose, g.pose, atol=1e-6))]
        key = (pts.shape, hash(pts.tobytes()),
               tuple((h.arm, hash(np.round(np.asarray(h.pose, float), 6).tobytes()), round(self.grasp_width(h), 5))
                     for h in hands))
        out = self._clean_cache.get(key)
        if out is None:
            if len(self._clean_cache) > 8:
                self._clean_cache.clear()
            earlier = [p for h in hands[1:] for p in self.hand_in_object(h)]
            out = self._clean_cache[key] = clean_model(pts, self.hand_in_object(g), earlier_pieces_in_object=earlier,
                                                       earlier_margin=self.EARLIER_HAND_MARGIN)
        return out

    def hand_in_object(self, g: HeldGrasp) -> list[np.ndarray]:
        """Vertex sets of the holding hand's convex pieces, in the object frame."""
        gm = self.grippers[g.arm]
        R, t = g.pose[:3, :3], g.pose[:3, 3]
        return [p.vertices @ R.T + t for p in gm.pieces(gm.position_for_width(self.grasp_width(g)))]

    def object_center(self, model_points: np.ndarray | None, grasp: HeldGrasp) -> np.ndarray:
        """Bounding-box center of the model; the grasp center when nothing is known yet."""
        if model_points is not None and len(model_points) >= self.config.min_model_points:
            return 0.5 * (model_points.min(0) + model_points.max(0))
        gm = self.grippers[grasp.arm]
        return grasp.pose[:3, :3] @ gm.grasp_center_for_width(self.grasp_width(grasp)) + grasp.pose[:3, 3]

    # Inflation of earlier hands when cleaning the model of their leftovers (m).
    EARLIER_HAND_MARGIN = 0.005

    # Pads this far past each other (negative gap): nothing can be between them.
    EMPTY_HAND_GAP = -0.005

    def _check_holding(self, g: HeldGrasp, q: np.ndarray) -> None:
        """The measured fingers of the holding hand must be able to hold something: when the
        pads have closed past each other the object is not in that hand (it slipped out in
        the handover, or was dropped), and views of an empty hand would be meaningless."""
        gm = self.grippers[g.arm]
        pos = float(np.asarray(q, float)[self.robot.q_index(gm.joint)])
        gap = gm.width(pos)
        if gap < self.EMPTY_HAND_GAP:
            raise PlannerInputError(
                f"grasp: the {g.arm} fingers are closed on nothing (measured {pos:.2f} rad, pads "
                f"{gap * 1000:.0f} mm apart; a {self.grasp_width(g) * 1000:.0f} mm grasp stops at "
                f"{gm.position_for_width(self.grasp_width(g)):.2f} rad): the object is not in the {g.arm} hand")

    def _held_width(self, g: HeldGrasp, q: np.ndarray | None) -> float:
        """Where the holding hand's fingers are: the measured opening when it is narrower
        than the grasp's width. The sim's reset grasp of the mug reports 84.5 mm while its
        fingers close to the 76 mm body (-0.116 rad, not -0.058): planned beside the
        reported width, the taker's fingertips met the giver's (code -4)."""
        w = self.grasp_width(g)
        if q is None:
            return w
        gm = self.grippers[g.arm]
        measured = gm.width(float(np.asarray(q, float)[self.robot.q_index(gm.joint)]))
        return float(min(w, max(measured, 0.0)))

    def _check_grasp(self, g: HeldGrasp, what: str) -> None:
        if g.arm not in ARMS:
            raise PlannerInputError(f"{what}: unknown arm '{g.arm}' (use 'left' or 'right')")
        if not valid_pose(g.pose):
            raise PlannerInputError(f"{what}: pose is not a valid rigid transform")
        if g.id >= self.FIRST_ID:
            known = self._issued.get(g.id)
            if known is None or not np.allclose(known, g.pose, atol=1e-4):
                raise PlannerInputError(f"{what}: unknown node (grasp id {g.id} was not issued by this "
                                        f"planner with that pose)")

    # -- service 1: views ---------------------------------------------------------------------
    def plan_views(self, grasp: HeldGrasp, q: np.ndarray | None = None,
                   model_points: np.ndarray | None = None, seed: int = 0) -> NodeViews:
        self._check_grasp(grasp, "grasp")
        if q is not None:
            self._check_holding(grasp, q)
        q = self.q_rest if q is None else self._within_limits(q)
        pts = None
        first_id, hist = self._last_call
        hist = hist if first_id <= grasp.id < self._next_id else []
        if model_points is not None and len(model_points) >= self.config.min_model_points:
            pts = self.cleaned(model_points, grasp, hist)
            if len(pts) < self.config.min_model_points:
                pts = None
        hull = None
        if pts is not None:
            try:
                hull = Hull.of(pts).points
            except GraspError:
                hull = None
        center = self.object_center(pts, grasp)
        nv = self.views.plan(grasp.arm, grasp.pose, self.grasp_width(grasp), center, q, hull, pts, seed=seed)
        if len(self._toured) > 64:
            self._toured.clear()
        self._toured[self._grasp_key(grasp)] = np.array([v.camera_in_object[:3, 3] for v in nv.reachable])
        return nv

    def _grasp_key(self, g: HeldGrasp) -> tuple:
        return g.arm, np.round(np.asarray(g.pose, float), 5).tobytes(), round(self.grasp_width(g), 5)

    # Unseen hull surface this close (m) to a hand is not "looked at" by that hand's tour: the
    # self filter removes the object's points within its robot padding (15 mm) of the hand,
    # and an unseen sample is one 6 mm from every point.
    TOURED_HAND_MARGIN = 0.02

    def _toured_see_once(self, call: "_Call", hist: list[HeldGrasp], q, pts, hull, targets: np.ndarray) -> np.ndarray:
        """_toured_see, computed once per plan_next_grasp call: every round ranks the same
        unseen hull samples, and the ray casts (and any tour planned anew) are its costliest part."""
        key = (np.asarray(targets, float).tobytes(), np.asarray(hull.points, float).tobytes())
        if key not in call.toured_see:
            call.toured_see[key] = self._toured_see(hist, q, pts, hull, targets)
        return call.toured_see[key].copy()

    def _toured_see(self, hist: list[HeldGrasp], q, pts, hull, targets: np.ndarray) -> np.ndarray:
        """Which target points a view of a grasp held so far looked at past the hull and that
        grasp's hand (the views its tour took; planned anew, other arm parked, for a grasp
        plan_views was not asked about), away from that hand."""
        seen = np.zeros(len(targets), bool)
        for h in hist:
            cams = self._toured.get(self._grasp_key(h))
            if cams is None:
                q_h = self.after_handover(q, Node(0, -1, h.arm, np.asarray(h.pose, float), self.grasp_width(h)))
                nv = self.views.plan(h.arm, h.pose, self.grasp_width(h), 0.5 * (pts.min(0) + pts.max(0)), q_h,
                                     hull.points, pts)
                cams = np.array([v.camera_in_object[:3, 3] for v in nv.reachable])
            todo = ~seen & ~inside_pieces(targets, self.hand_in_object(h), self.TOURED_HAND_MARGIN)
            if not len(cams) or not todo.any():
                continue
            gm = self.grippers[h.arm]
            scene = OcclusionScene([(hull.points, hull.faces)]
                                   + hand_meshes(gm.pieces(gm.position_for_width(self.grasp_width(h))), h.pose))
            idx = np.flatnonzero(todo)
            for c in cams:
                seen[idx] |= scene.visible(c, targets[idx])
        return seen

    # -- service 2: next grasp ------------------------------------------------------------------
    def candidates(self, model_points: np.ndarray, seed: int = 0, avoid: list = ()):
        c = self.config
        return grasp_candidates(model_points, self.grippers, self.placement, c.max_candidates, seed,
                                c.grasp_samples, c.approaches, c.friction, avoid=avoid,
                                max_com_offset=np.inf, min_support=0.0, weak_fallback=False,
                                depths=c.grasp_depths)

    def plan_next_grasp(self, model_points: np.ndarray, current: HeldGrasp, history: list[HeldGrasp],
                        selector: str = "", seed: int = 0, q: np.ndarray | None = None,
                        max_plans: int = 5, object_mass: float | None = None) -> NextGraspResult:
        """Candidates -> hold margins -> observation graph -> selector -> the ranking
        (firm grasps in the selector's order, then the rest steadiest first) -> handover
        motions for the best ones. `object_mass` (kg): the held object's measured weight;
        None: the hull's volume at `assumed_density` (orders grasps, refuses none on weight)."""
        t0 = time.perf_counter()
        name = selector or self.config.default_selector
        try:
            sel = make_selector(name)
        except UnknownSelector as e:
            return NextGraspResult(False, str(e.args[0]), [], None)
        try:
            self._check_grasp(current, "current")
            for i, h in enumerate(history):
                self._check_grasp(h, f"history[{i}]")
            if q is not None:
                self._check_holding(current, q)
            if object_mass is not None and not (np.isfinite(object_mass) and object_mass >= 0.0):
                raise PlannerInputError(f"object mass {object_mass} kg is not a weight (finite, >= 0)")
        except PlannerInputError as e:
            return NextGraspResult(False, str(e), [], None)
        pts = np.asarray(model_points, float).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        hist = list(history)
        if not any(np.allclose(h.pose, current.pose, atol=1e-6) and h.arm == current.arm for h in hist):
            hist.append(current)
        observed = pts
        pts = self.cleaned(pts, current, hist)
        # plan_views of a grasp issued now cleans the model of these hands too (views as promised).
        self._last_call = (self._next_id, hist)
        if len(pts) < self.config.min_model_points:
            return NextGraspResult(False, f"no candidate: model cloud has {len(pts)} points "
                                          f"(need >= {self.config.min_model_points})", [], None)
        try:
            hull = Hull.of(pts)
        except GraspError as e:
            return NextGraspResult(False, f"no candidate: {e}", [], None)
        q = self.q_rest if q is None else self._within_limits(q)
        call = _Call(self._held_width(current, q))
        result = self._plan_ranked(call, pts, hull, current, hist, sel, name, seed, q, max_plans, t0, observed,
                                   object_mass)
        result.seconds = time.perf_counter() - t0
        return result

    def hold_margins(self, cands, pts: np.ndarray, hull: Hull, current: HeldGrasp,
                     object_mass: float | None, call: "_Call") -> tuple[list, float, bool]:
        """The stability model's Hold of every candidate (worst orientation of all: a tour
        turns the hand every way), the weight used (kg) and whether it was measured."""
        c = self.config
        measured = object_mass is not None
        mass = float(object_mass) if measured else c.assumed_density * hull_volume(hull)
        gm = self.grippers[current.arm]
        if call.com is None:
            held = self.hand_in_object(current)
            call.com = com_estimate(hull, pts, covered=lambda s: inside_pieces(s, held, self.TOURED_HAND_MARGIN))
        com, com_error = call.com
        grip = self._grip(gm)
        holds = [hold_margin(pts, cnd.pose, gm, cnd.width, grip, mass, com, com_error) for cnd in cands]
        return holds, mass, measured

    def _grip(self, gm) -> GripModel:
        if self._grip_model is None:    # both hands share one geometry and the sim's coefficients
            self._grip_model = GripModel.of(gm)
        return self._grip_model

    def _plan_ranked(self, call: "_Call", pts, hull, current: HeldGrasp, hist, sel, name, seed, q, max_plans, t0,
                     observed, object_mass) -> NextGraspResult:
        # The next grasp must fit beside the hand holding the object now.
        c = self.config
        avoid = [(current.arm, np.asarray(current.pose, float), call.held_width)]
        try:
            cands = grasp_candidates(pts, self.grippers, self.placement, c.max_candidates, seed,
                                     c.grasp_samples, c.approaches, c.friction, hull=hull,
                                     avoid=avoid, max_com_offset=np.inf, min_support=0.0,
                                     weak_fallback=False, depths=c.grasp_depths)
            hull_error = ""
        except GraspError as e:
            cands, hull_error = [], str(e)
        if hull_error and "too big" in hull_error:
            return NextGraspResult(False, f"no candidate: {hull_error}", [], None)
        holds, mass, measured = self.hold_margins(cands, pts, hull, current, object_mass, call)
        # Grasps across a wall cost seconds to sample: they join when no hull grasp is firm
        # (a hull that is the object needs none; a bowl's or a cup's rim may).
        if c.wall_grasp_max > 0 and c.wall_grasp_tries > 0 and not any(h.margin >= c.firm_hold_margin
                                                                         for h in holds):
            walls = wall_grasp_candidates(pts, self.grippers[current.arm], hull, self.placement, seed,
                                          c.wall_grasp_tries, c.wall_grasp_max, max_com_offset=np.inf,
                                          min_support=0.0, approach_distance=c.approach_distance, avoid=avoid)
            if walls:
                cands = cands + walls
                holds += self.hold_margins(walls, pts, hull, current, object_mass, call)[0]
        if not cands:
            why = hull_error or "no grasp candidate"
            return NextGraspResult(False, f"no candidate: {why}; no grasp across a wall either", [], None)
        # Refused, with the measured weight: grasps predicted to slip with the center of mass
        # where it is estimated (nominal margin below min_hold_margin), and grasps that would
        # not hold with it somewhere the partial model still allows (bounded margin below 0:
        # a tall bottle seen from one side, its weight past the hand). Kept, ranked last:
        # those the model cannot score (a side's pads touch nothing it has seen, or the object
        # reaches the open pads): in the sim's hold test about half of them held
        # (hold_benchmark), the object shifting into the pads. (Unscored grasps too when the
        # pads could not carry the weight even on their whole faces: 2 mu F.)
        floor, robust = (c.min_hold_margin, 0.0) if measured else (-np.inf, -np.inf)
        grip = self._grip(self.grippers[current.arm])
        liftable = not measured or mass * GRAVITY <= 2.0 * grip.friction * grip.pinch_force
        kept = [(cnd, h) for cnd, h in zip(cands, holds)
                if (h.margin <= -1.0 and liftable) or (h.nominal >= floor and h.margin >= robust)]
        if not kept:
            best = max(holds, key=lambda h: (min(h.nominal - floor, h.margin - robust), h.nominal))
            return NextGraspResult(False, f"no candidate: none of {len(cands)} grasps would hold the measured "
                                          f"{mass:.3f} kg: the best has hold margin {best.nominal:+.2f} "
                                          f"(floor {floor:+.2f}), {best.margin:+.2f} with the center of mass "
                                          f"anywhere within its error (floor {robust:+.2f}): {best.why()}", [], None)
        # The firm grasps are searched first, alone: the others come after every firm one in
        # the ranking, so their graph nodes (handover IK) and views are computed only when no
        # firm grasp can be handed over.
        firm = [(cnd, h) for cnd, h in kept if h.margin >= c.firm_hold_margin]
        rest = [(cnd, h) for cnd, h in kept if h.margin < c.firm_hold_margin]
        result = None
        for stage in ([firm, rest] if firm and rest else [kept]):
            result = self._search(call, stage, pts, hull, current, hist, sel, name, seed, q, max_plans, t0,
                                  observed, mass, measured)
            if result.success or self._out_of_time(t0, False):
                break
        return result

    def _search(self, call: "_Call", kept, pts, hull, current: HeldGrasp, hist, sel, name, seed, q, max_plans, t0,
                observed, mass: float, measured: bool) -> NextGraspResult:
        """Graph, selector and handover motions over the candidates `kept` ((candidate, Hold))."""
        c = self.config
        cur = Node(0, -1, current.arm, np.asarray(current.pose, float), call.held_width,
                   wall=self._holds_wall(call, current, hull))
        nodes = [cur]
        for cnd, h in kept:
            gid = self._next_id
            self._next_id += 1
            self._issued[gid] = np.asarray(cnd.pose, float)
            for arm in (other_arm(current.arm), current.arm):
                nodes.append(Node(len(nodes), gid, arm, cnd.pose, cnd.width, cnd.score, wall=cnd.wall,
                                  com_offset=cnd.com_offset, hold=h))
        only = None if c.full_graph else [0]
        graph = self.builder.build(nodes, hull.points, hull.centroid, only_from=only, seed=seed, q0=q)
        rng = np.random.default_rng(seed)
        ctx = SelectionContext(graph, 0, hist, rng, self.placement,
                               node_views=lambda i: self._node_views(graph, i, q, pts, hull),
                               model_points=pts, hull=hull, observed_points=observed,
                               views_see=lambda i, targets: self._views_see(graph, i, q, pts, hull, targets),
                               toured_see=lambda targets: self._toured_see_once(call, hist, q, pts, hull, targets))
        ranked = firm_first(sel.rank(ctx), graph.nodes, c.firm_hold_margin)
        if not ranked:
            return NextGraspResult(False, f"no candidate: none of {len(kept)} grasp candidates has a "
                                          f"collision-free handover from the current grasp", [], graph,
                                   seconds=time.perf_counter() - t0,
                                   predicted_unseen_fraction=_unseen(sel))
        # Handovers whose motions are collision-free all the way; among them those whose
        # opening giver may nudge the object the taker now holds (a deep grasp's fingertips
        # swing in as they open) come after the ones that do not, filling the alternatives
        # together (they matter when grasps fail).
        clear, touching = [], []
        skin_geom = skin(pts) if cur.wall or any(graph.nodes[i].wall for i in ranked) else None
        misses = 0
        for i in ranked:
            have = bool(clear or touching)
            if len(clear) >= max_plans or (have and misses >= c.alternative_tries) or self._out_of_time(t0, have):
                break
            p = self.handovers.plan(graph, cur, graph.nodes[i], hull.points, q, "all", skin_geom)
            if p is None:
                misses += 1
                continue
            misses = 0
            (touching if p.release_touches else clear).append(p)
        plans = (clear + touching)[:max_plans]
        if not plans:
            # The selector's estimate of what is still unseen holds without a plan too: the
            # finish rule asks it when no re-grasp can happen.
            return NextGraspResult(False, "no candidate: no handover has collision-free approach and "
                                          "retreat motions", [], graph, seconds=time.perf_counter() - t0,
                                   predicted_unseen_fraction=_unseen(sel))
        touches = any(p.release_touches for p in plans)
        h = plans[0].node.hold
        checks = (f" (hold margin {h.margin:+.2f}, {mass:.3f} kg {'measured' if measured else 'assumed'}: "
                  f"{h.why()})")
        if touches:
            checks += " (the giver's opening fingers may touch the object the taker holds)"
        return self._planned(plans, graph, ranked, current, pts, q, seed, name, checks, sel, t0)

    HARD_STOP = HARD_STOP   # core/budget.py: the executive's planning timeout depends on it

    def _out_of_time(self, t0: float, have_plans: bool) -> bool:
        """Stop trying handovers: the budget is spent and one is found, or it is spent
        HARD_STOP times over."""
        spent = time.perf_counter() - t0
        return spent > self.config.time_budget * (1.0 if have_plans else self.HARD_STOP)

    def _planned(self, plans, graph, ranked, current, pts, q, seed, name, checks, sel, t0) -> NextGraspResult:
        predicted = getattr(sel, "predicted_for", None)
        unseen = _unseen(sel)
        for p in plans:
            p.predicted_unseen_fraction = unseen
            if predicted is not None:
                p.predicted_update_ratio = float(predicted(p.node.index))
        # Views of the current node, for inspection of the graph.
        rv = {0: self.plan_views(current, q, pts, seed=seed).count}
        return NextGraspResult(True, f"{len(ranked)} candidates, selector '{name}'{checks}", plans, graph,
                               seconds=time.perf_counter() - t0, reachable_views=rv,
                               predicted_update_ratio=plans[0].predicted_update_ratio,
                               predicted_unseen_fraction=unseen)

    def after_handover(self, q_handover: np.ndarray, receiver: Node) -> np.ndarray:
        """The configuration plan_views will be asked about after this handover: the
        receiver holds the object at the handover posture (fingers at the grasp width), the
        giver is open and parked."""
        q = np.array(q_handover, float)
        giver = other_arm(receiver.arm)
        for j in ARM_JOINTS[giver]:
            q[self.robot.q_index(j)] = PARKED.get(j, 0.0)
        gg, gr = self.grippers[giver], self.grippers[receiver.arm]
        q[self.robot.q_index(gg.joint)] = gg.open_position
        q[self.robot.q_index(gr.joint)] = gr.position_for_width(receiver.width)
        return self._within_limits(q)

    def _node_views(self, graph: ObservationGraph, i: int, q, pts, hull) -> NodeViews:
        """Views of node i as plan_views will see them once the handover to it is done
        (the measured q for the current node and nodes without a handover from it)."""
        node = graph.nodes[i]
        e = graph.edge(0, i) if i != 0 else None
        q_views = self.after_handover(e.q, node) if e is not None else q
        return self.views.plan(node.arm, node.pose, node.width, 0.5 * (pts.min(0) + pts.max(0)), q_views,
                               hull.points, pts)

    def _views_see(self, graph: ObservationGraph, i: int, q, pts, hull, targets: np.ndarray) -> np.ndarray:
        """Which target points node i's reachable views see past the hull and its own hand."""
        node = graph.nodes[i]
        seen = np.zeros(len(targets), bool)
        views = self._node_views(graph, i, q, pts, hull).reachable
        if not views:
            return seen
        gm = self.grippers[node.arm]
        scene = OcclusionScene([(hull.points, hull.faces)]
                               + hand_meshes(gm.pieces(gm.position_for_width(node.width)), node.pose))
        for v in views:
            seen |= scene.visible(v.camera_in_object[:3, 3], targets)
        return seen

    def _holds_wall(self, call: "_Call", g: HeldGrasp, hull: Hull) -> bool:
        """Does the holding hand reach inside the hull (a wall grasp, the sim's rim grasp of a bowl)?
        Once per plan_next_grasp call: every stage asks about the same grasp and hull."""
        if call.holds_wall is None:
            try:
                deep = convex(hull.eroded_points(WALL_DEPTH))
            except Exception:   # a hull too thin to erode: nothing is deep inside it
                call.holds_wall = False
            else:
                call.holds_wall = is_wall_grasp(self.placement, g.arm, np.asarray(g.pose, float), call.held_width,
                                                deep)
        return call.holds_wall
