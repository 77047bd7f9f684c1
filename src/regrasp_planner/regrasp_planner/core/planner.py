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
    max_com_offset: float = 0.035
    # Relaxed rounds (the limit doubled, then dropped) try contact lines nearer the center
    # first, in bands this wide past max_com_offset (steadiest_first).
    relaxed_com_band: float = 0.005
    # Plans with motions checked against the other arm only right after each center-of-mass
    # limit's rounds (True), or only once every round with checked motions has failed (False).
    unchecked_after_each_limit: bool = False
    min_contact_support: float = 0.12   # fraction of each fingertip's face on the object
    # What every fingertip must still cover when the broad-contact rule is relaxed: a
    # fingertip over nothing in the model (an opening) closes on air, and the rounds
    # without it come last.
    min_contact_floor: float = 0.02
    # Grasps across a wall, a fingertip inside the hull (a bowl's rim), joined to the hull's
    # when these alone fail: samples tried and most kept per call (0 = none).
    wall_grasp_tries: int = 1000
    wall_grasp_max: int = 20
    # How much deeper than the pad centers (m) a grasp's contacts are tried first, deepest
    # collision-free kept: more of the object between the fingers holds better, and less of
    # its bulk is left past the contact line to pivot it out of the fingers.
    grasp_depths: tuple = (0.02, 0.01, 0.0)
    # Largest distance (m) of the hull centroid past the contacts along the fingers, with
    # the broad-contact rule (dropped with it): an object whose weight hangs far past the
    # fingertips pivots out of them; objects with no other grasp reach the relaxed rounds.
    max_overhang: float = 0.015
    approach_distance: float = 0.08
    # Clearance (m) the two hands keep from each other at the handover posture and along the
    # taker's motions and closing (the giver's way out is driven with contact allowed): joint
    # encoder bias puts the real hands a few millimeters off the model's, so plans that
    # bring them within that of each other collide.
    hand_clearance: float = 0.004
    handover_restarts: int = 2
    handover_center_tolerance: float = 0.08
    min_model_points: int = 30
    # Seconds of planning after which a round under way stops trying handovers once it has
    # one, and no further round of candidates starts once the rounds so far left something
    # unchecked to plan instead; every search stops at HARD_STOP times the budget, which
    # must end before the executive stops waiting (its planning_timeout, checked when a
    # session starts).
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


class PlannerInputError(ValueError):
    """A request the planner cannot serve (message says why)."""


def steadiest_first(ranked: list[int], nodes, limit: float, band: float) -> list[int]:
    """A relaxed round's order: contact lines nearer the center first, in bands `band` wide
    past the strict limit (the selector's order within a band). Past the strict limit the
    object hangs from the line with a lever that grows with the distance: the spray bottle
    slipped out of the taking hand at its tour's first motion in the four benchmark runs
    whose grasp lay 49-66 mm from its center of mass (the sim's truth), while eight at
    22-33 mm held; the view-aware order had put those above grasps nearer the center."""
    def band_of(i: int) -> float:
        off = nodes[i].com_offset
        return np.floor(max(off - limit, 0.0) / band) if np.isfinite(off) else np.inf
    return sorted(ranked, key=band_of)


def valid_pose(T: np.ndarray) -> bool:
    T = np.asarray(T, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[:3, :3]
    return bool(np.allclose(R.T @ R, np.eye(3), atol=1e-3) and np.linalg.det(R) > 0)


class Planner:
    """Everything the planner knows about the robot, built once from the URDF."""

    FIRST_ID = 1000
    # Wall grasps' contact support needed in the strict rounds (all fingertips touch a wall
    # more narrowly than a face: the bowl's that held had 0.07-0.09 at the least one).
    WALL_STRICT_SUPPORT = 0.06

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
        # Per plan_next_grasp call, shared by its rounds: the wall grasps (sampled at the first
        # round that wants them) and whether the holding hand reaches inside the hull.
        self._per_call: dict = {}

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

    def _toured_see_once(self, hist: list[HeldGrasp], q, pts, hull, targets: np.ndarray) -> np.ndarray:
        """_toured_see, computed once per plan_next_grasp call: every round ranks the same
        unseen hull samples, and the ray casts (and any tour planned anew) are its costliest part."""
        memo = self._per_call.setdefault("toured_see", {})
        key = (np.asarray(targets, float).tobytes(), np.asarray(hull.points, float).tobytes())
        if key not in memo:
            memo[key] = self._toured_see(hist, q, pts, hull, targets)
        return memo[key].copy()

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
                                max_com_offset=c.max_com_offset, depths=c.grasp_depths)

    def plan_next_grasp(self, model_points: np.ndarray, current: HeldGrasp, history: list[HeldGrasp],
                        selector: str = "", seed: int = 0, q: np.ndarray | None = None,
                        max_plans: int = 5) -> NextGraspResult:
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
        # Stable grasps first: contact line near the center of mass, every fingertip on a
        # broad patch of the object (no rims, thin walls or edges). When none can be handed
        # over, accept narrow contacts, then grasps farther from the center, rather than give up.
        limit = self.config.max_com_offset
        support = self.config.min_contact_support
        result = None
        floor = min(self.config.min_contact_floor, support)
        rounds = [(1.0, support), (1.0, floor), (2.0, support), (2.0, floor), (np.inf, floor)] if support > 0 \
            else [(1.0, floor), (2.0, floor), (np.inf, floor)]
        if floor > 0:
            rounds.append((np.inf, 0.0))
        # Wall grasps join from the second round on, the hull's best round first alone: the
        # objects whose hull holds (mugs and cups too) keep their grasps.
        walls = [False] + [self.config.wall_grasp_max > 0 and self.config.wall_grasp_tries > 0] * (len(rounds) - 1)
        if walls[1]:
            rounds.insert(1, rounds[0])
            walls.insert(1, True)
        self._per_call = {"held_width": self._held_width(current, q)}
        # Checked motions first, every round of them; then the steadiest round with candidates
        # but no checked plan tries motions checked against the other arm only (they may
        # brush the object in the giver's hand), then the postures alone. Benchmark logs of
        # 30 runs: such "other arm only" plans failed 4 of 4 times on the bowl (3 grasp
        # failures, one of which knocked it out of the giver's hand; once it slipped out of
        # the taker before its tour), while the checked relaxed rounds' plans held 12 of 20
        # bowl handovers and 21 of 22 of the other objects' (the spray bottle's far-off
        # grasps, which slip out in the tour, aside). Before, the other-arm plans came after
        # each center-of-mass limit's rounds (`unchecked_after_each_limit`).
        first_unchecked = group_unchecked = None    # (round, its stash) with candidates but no checked plan
        budget_note = ""
        for k, ((relax, min_support), with_walls) in enumerate(zip(rounds, walls)):
            self._per_call.pop("unchecked", None)
            result = self._plan_with(pts, hull, current, hist, sel, name, seed, q, max_plans, limit * relax, t0,
                                     observed, min_support, with_walls)
            if "unchecked" in self._per_call:
                group_unchecked = group_unchecked or (k, self._per_call["unchecked"])
                first_unchecked = first_unchecked or group_unchecked
            if result.success or result.graph is None and "too big" in result.message and not with_walls:
                break
            # Past the budget only when the rounds so far left something to fall back on.
            spent = k + 1 < len(rounds) and self._out_of_time(t0, first_unchecked is not None)
            last_of_group = spent or k + 1 == len(rounds) or rounds[k + 1][0] != relax
            if self.config.unchecked_after_each_limit and last_of_group and group_unchecked is not None:
                (j, stash), group_unchecked = group_unchecked, None
                fallback = self._unchecked_plans(stash, current, seed, t0, "robot")
                if fallback is not None:
                    result = fallback
                    relax, min_support = rounds[j]
                    break
            if spent:
                budget_note = (f" (planning budget of {self.config.time_budget:g} s spent after {k + 1} of "
                               f"{len(rounds)} candidate rounds)")
                break
        levels = ("none",) if self.config.unchecked_after_each_limit else ("robot", "none")
        for level in levels:
            if result.success or first_unchecked is None:
                break
            j, stash = first_unchecked
            fallback = self._unchecked_plans(stash, current, seed, t0, level)
            if fallback is not None:
                result = fallback
                relax, min_support = rounds[j]
        if result.success and relax > 1.0:
            result.message += f" (contact line up to {limit * relax * 1000:.0f} mm from the center)" \
                if np.isfinite(relax) else " (any contact line: no grasp near the center fits)"
        if result.success and 0 < min_support < support:
            result.message += " (narrow contacts: no grasp with broad contact could be handed over)"
        elif result.success and min_support <= 0 < support:
            result.message += (" (fingertips off the model: no grasp touching it with every fingertip "
                               "could be handed over)")
        result.message += budget_note
        result.seconds = time.perf_counter() - t0
        return result

    def _plan_with(self, pts, hull, current: HeldGrasp, hist, sel, name, seed, q, max_plans, com_limit,
                   t0, observed=None, min_support: float = 0.0, with_walls: bool = False) -> NextGraspResult:
        # The next grasp must fit beside the hand holding the object now.
        c = self.config
        held_width = self._per_call["held_width"]
        avoid = [(current.arm, np.asarray(current.pose, float), held_width)]
        try:
            cands = grasp_candidates(pts, self.grippers, self.placement, c.max_candidates, seed,
                                     c.grasp_samples, c.approaches, c.friction, hull=hull,
                                     avoid=avoid, max_com_offset=com_limit,
                                     min_support=min_support, weak_fallback=False, depths=c.grasp_depths,
                                     max_overhang=c.max_overhang if min_support > 0 else np.inf)
            hull_error = ""
        except GraspError as e:
            cands, hull_error = [], str(e)
        if with_walls:
            # Sampled once per call (the rounds only filter them): seconds per sampling.
            if "walls" not in self._per_call:
                self._per_call["walls"] = wall_grasp_candidates(
                    pts, self.grippers[current.arm], hull, self.placement, seed, c.wall_grasp_tries,
                    c.wall_grasp_max, max_com_offset=np.inf, min_support=0.0,
                    approach_distance=c.approach_distance, avoid=avoid)
            cands = cands + [g for g in self._per_call["walls"] if g.com_offset <= com_limit and g.support >= min(
                min_support, self.WALL_STRICT_SUPPORT)]
        if not cands:
            why = hull_error or "no grasp candidate"
            if with_walls:
                why += "; no grasp across a wall either"
            return NextGraspResult(False, f"no candidate: {why}", [], None)
        cur = Node(0, -1, current.arm, np.asarray(current.pose, float), held_width,
                   wall=self._holds_wall(current, hull))
        nodes = [cur]
        for cnd in cands:
            gid = self._next_id
            self._next_id += 1
            self._issued[gid] = np.asarray(cnd.pose, float)
            for arm in (other_arm(current.arm), current.arm):
                nodes.append(Node(len(nodes), gid, arm, cnd.pose, cnd.width, cnd.score, wall=cnd.wall,
                                  com_offset=cnd.com_offset))
        only = None if self.config.full_graph else [0]
        graph = self.builder.build(nodes, hull.points, hull.centroid, only_from=only, seed=seed, q0=q)
        rng = np.random.default_rng(seed)
        ctx = SelectionContext(graph, 0, hist, rng, self.placement,
                               node_views=lambda i: self._node_views(graph, i, q, pts, hull),
                               model_points=pts, hull=hull, observed_points=observed,
                               views_see=lambda i, targets: self._views_see(graph, i, q, pts, hull, targets),
                               toured_see=lambda targets: self._toured_see_once(hist, q, pts, hull, targets))
        ranked = sel.rank(ctx)
        if com_limit > c.max_com_offset:
            ranked = steadiest_first(ranked, graph.nodes, c.max_com_offset, c.relaxed_com_band)
        if not ranked:
            return NextGraspResult(False, f"no candidate: none of {len(cands)} grasp candidates has a "
                                          f"collision-free handover from the current grasp", [], graph,
                                   seconds=time.perf_counter() - t0)
        # Handovers whose motions are collision-free all the way first; then ones whose
        # opening giver may nudge the object the taker now holds (a deep reset grasp's
        # fingertips swing in as they open: every box handover from it), filling the
        # alternatives together (they matter when grasps fail). The fallbacks wait for the
        # other rounds (plan_next_grasp).
        clear, touching = [], []
        skin_geom = skin(pts) if cur.wall or any(graph.nodes[i].wall for i in ranked) else None
        for i in ranked:
            if len(clear) >= max_plans or self._out_of_time(t0, bool(clear or touching)):
                break
            p = self.handovers.plan(graph, cur, graph.nodes[i], hull.points, q, "all", skin_geom)
            if p is not None:
                (touching if p.release_touches else clear).append(p)
        plans = (clear + touching)[:max_plans]
        if not plans:
            self._per_call["unchecked"] = (graph, cur, ranked, hull, pts, skin_geom, name, q, max_plans, sel)
            return NextGraspResult(False, "no candidate: no handover has collision-free approach and "
                                          "retreat motions", [], graph, seconds=time.perf_counter() - t0)
        touches = any(p.release_touches for p in plans)
        checks = " (the giver's opening fingers may touch the object the taker holds)" if touches else ""
        return self._planned(plans, graph, ranked, current, pts, q, seed, name, checks, sel, t0)

    HARD_STOP = HARD_STOP   # core/budget.py: the executive's planning timeout depends on it

    def _out_of_time(self, t0: float, have_plans: bool) -> bool:
        """Stop trying handovers: the budget is spent and one is found, or it is spent
        HARD_STOP times over."""
        spent = time.perf_counter() - t0
        return spent > self.config.time_budget * (1.0 if have_plans else self.HARD_STOP)

    def _unchecked_plans(self, stash, current: HeldGrasp, seed: int, t0: float,
                         level: str) -> NextGraspResult | None:
        """A fallback from a round that had candidates but no checked motions: "robot", the
        motions checked against the other arm only (they may brush the object in the giver's
        hand), or "none", the postures alone. A taker that meets the giver's fingers stops
        the handover (the sim's code -4) and can knock the object out of the giver's hand."""
        graph, cur, ranked, hull, pts, skin_geom, name, q, max_plans, sel = stash
        checks = {"robot": " (motions checked against the other arm only: they may brush the object in the "
                           "giver's hand)",
                  "none": " (motions not collision-free: the arms may brush each other or the object on the "
                          "way)"}[level]
        plans = []
        for i in ranked:
            if level != "none" and self._out_of_time(t0, bool(plans)):   # the postures alone are quick
                break
            p = self.handovers.plan(graph, cur, graph.nodes[i], hull.points, q, level, skin_geom)
            if p is not None:
                plans.append(p)
            if len(plans) >= max_plans:
                break
        if not plans:
            return None
        return self._planned(plans, graph, ranked, current, pts, q, seed, name, checks, sel, t0)

    def _planned(self, plans, graph, ranked, current, pts, q, seed, name, checks, sel, t0) -> NextGraspResult:
        predicted = getattr(sel, "predicted_for", None)
        unseen = float(getattr(sel, "predicted_unseen_fraction", -1.0))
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

    def _holds_wall(self, g: HeldGrasp, hull: Hull) -> bool:
        """Does the holding hand reach inside the hull (a wall grasp, the sim's rim grasp of a bowl)?
        Once per plan_next_grasp call: every round asks about the same grasp and hull."""
        if "holds_wall" not in self._per_call:
            try:
                deep = convex(hull.eroded_points(WALL_DEPTH))
            except Exception:   # a hull too thin to erode: nothing is deep inside it
                self._per_call["holds_wall"] = False
            else:
                self._per_call["holds_wall"] = is_wall_grasp(self.placement, g.arm, np.asarray(g.pose, float),
                                                             self._per_call["held_width"], deep)
        return self._per_call["holds_wall"]
