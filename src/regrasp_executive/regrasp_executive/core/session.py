"""Algorithm 1 of the paper as a state machine, free of ROS.

The session talks to the rest of the system only through `Ports` (sim, perception,
planner calls that the node implements over ROS with timeouts), so the loop's
logic — observe, check finish, plan, hand over, detect grasp failure, retry — is
one piece of plain Python that says what happens and in which order.
"""
from __future__ import annotations

import enum
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Optional, Protocol, Sequence

import numpy as np

from regrasp_common.core import robot as rd
from regrasp_common.core.transforms import rotation_angle
from regrasp_planner.core import finish


class State(enum.IntEnum):
    """Same numbering as regrasp_interfaces/msg/ModelingStatus STATE_*."""
    IDLE = 0
    RESETTING = 1
    OBSERVE = 2
    CHECK_FINISH = 3
    PLAN_NEXT_GRASP = 4
    HANDOVER = 5
    DONE = 6
    GAVE_UP = 7
    ABORTED = 8


class Cancelled(Exception):
    """The user cancelled the session."""


class PortError(RuntimeError):
    """A call to another node failed, timed out, or its node is gone."""


class ObjectLost(RuntimeError):
    """The object is no longer in a hand: nothing more can be observed."""


@dataclass
class GraspSpec:
    """A grasp (hand pose in the object frame, arm) as the executive tracks it."""
    arm: str
    pose: np.ndarray  # 4x4, hand tool frame in the object frame
    width: float = 0.0
    score: float = 0.0
    id: int = 0

    def as_dict(self) -> dict:
        return {"id": int(self.id), "arm": self.arm, "width": float(self.width), "score": float(self.score),
                "pose": np.asarray(self.pose, dtype=float).round(6).tolist()}


@dataclass
class View:
    index: int
    joint_names: list[str]
    positions: list[float]


@dataclass
class Handover:
    grasp: GraspSpec
    joint_names: list[str]
    approach: list[float]
    handover: list[float]
    retreat: list[float]
    expected_gripper_position: float
    predicted_update_ratio: float = -1.0   # the selector's estimate for this grasp (-1: none)
    predicted_unseen_fraction: float = -1.0   # ... of the model's surface still to see (-1: none)


@dataclass
class Motion:
    ok: bool
    message: str = ""
    collision: bool = False


@dataclass
class GripperResult:
    ok: bool
    measured_position: float
    stalled: bool
    message: str = ""


@dataclass
class ViewAdded:
    points_in_model: int
    accepted: bool = True
    # The holding hand's pose in the object frame as perception now estimates it
    # (kinematics at the grasp, refined by registration); None when not reported.
    hand_in_object: Optional[np.ndarray] = None


@dataclass
class FinishCheck:
    finished: bool
    update_ratio: float
    new_voxels: int
    model_voxels: int


def motion_duration(current: dict, joint_names: Sequence[str], positions: Sequence[float],
                    max_joint_speed: float, min_motion_time: float) -> float:
    """Duration of a straight joint-space move from `current` (name -> position): no joint
    faster than max_joint_speed (a faster arm lets a held object slip), at least
    min_motion_time."""
    delta = max((abs(p - current[j]) for j, p in zip(joint_names, positions)), default=0.0)
    return max(float(min_motion_time), delta / float(max_joint_speed))


class Ports(Protocol):
    """What the session needs from the other nodes. Every call raises PortError on
    failure or timeout (never hangs)."""

    def reset_sim(self, obj: str, arm: str, seed: int) -> GraspSpec: ...
    def reset_model(self, arm: str) -> None: ...
    def plan_views(self, grasp: GraspSpec) -> list[View]: ...
    def move(self, joint_names: Sequence[str], positions: Sequence[float],
             allow_contact: bool = False) -> Motion: ...
    def capture_and_add(self, object_may_have_moved: bool = False) -> ViewAdded: ...
    def check_finish(self, threshold: float) -> FinishCheck: ...
    # -> (ranked handovers, why there is none, the selector's estimate of the share of the
    # model's surface still to see: also without a handover; -1: none).
    def plan_next_grasp(self, current: GraspSpec, history: Sequence[GraspSpec], selector: str,
                        seed: int) -> tuple[list[Handover], str, float]: ...
    def gripper(self, arm: str, target: float) -> GripperResult: ...
    def commit_grasp(self, new_arm: str) -> int: ...
    def save_model(self, out_dir: str) -> tuple[str, str, int]: ...
    # Optional (a Ports without it gets no pictures): an observer's RGB picture (H x W x 3
    # uint8) of the robot holding the object, for the session report.
    def render_observer(self) -> np.ndarray: ...
    # Optional (a Ports without it weighs nothing): the mass (kg) each wrist's force/torque
    # sensor carries besides its own hand, from readings taken after the call, the arms still.
    def wrist_loads(self) -> dict[str, float]: ...


# What each port call spends its time on, for the session's timeline (report).
PORT_ACTIVITY = {"plan_views": "planning", "plan_next_grasp": "planning", "move": "motion", "gripper": "motion",
                 "reset_sim": "motion", "capture_and_add": "perception", "check_finish": "perception",
                 "commit_grasp": "perception", "reset_model": "perception", "save_model": "perception",
                 "render_observer": "report", "wrist_loads": "motion"}


class TimedPorts:
    """Ports that log every call's activity and wall-time interval [activity, name, t0, t1]
    (s since the session started) into `calls`; everything else passes through."""

    def __init__(self, ports, calls: list, clock: Callable[[], float]):
        self._ports, self._calls, self._clock = ports, calls, clock

    def __getattr__(self, name):
        fn = getattr(self._ports, name)
        activity = PORT_ACTIVITY.get(name)
        if activity is None or not callable(fn):
            return fn

        def timed(*args, **kwargs):
            t0 = self._clock()
            try:
                return fn(*args, **kwargs)
            finally:
                self._calls.append([activity, name, round(t0, 3), round(self._clock(), 3)])
        return timed


@dataclass
class SessionConfig:
    object: str
    selector: str = "view_aware"
    update_ratio_threshold: float = 0.1
    seed: int = 0
    initial_arm: str = "left"
    output_dir: str = ""
    max_regrasps: int = 10
    # When the session is finished (regrasp_planner/core/finish.py): "prediction" = no
    # reachable grasp is predicted to add >= r of new surface (the measured update ratio
    # where there is no prediction); "update_ratio" = the paper's Algorithm 3 (u < r);
    # "auto" = "update_ratio" for the paper's selector, "prediction" otherwise.
    finish_rule: str = "auto"
    # Plans tried after every candidate of the previous one failed, before giving up.
    replans: int = 3
    # The gripper joint's open and closed positions (rad; TALOS: the pads 92 mm apart, closed on nothing).
    gripper_open: float = rd.GRIPPER_OPEN
    gripper_closed: float = rd.GRIPPER_CLOSED
    # Fingers that end this close to the commanded closed position closed on nothing.
    grasp_failure_tolerance: float = 0.05
    # Fingers that close this much further than the grasp width allows missed the object
    # (or caught a thin edge): also a grasp failure.
    grasp_width_margin: float = 0.2
    # Fingers that stop this much before the grasp width's position were blocked before
    # reaching the object where it was planned (the other hand's fingers, or the object
    # is not where the plan put it): also a grasp failure.
    grasp_early_margin: float = 0.12
    # Handover release in two steps: the giver first opens this much (rad) past its hold
    # and the taker's fingers are checked; fingers that then close further than
    # release_slip_tolerance did not hold the object, and the giver takes it back.
    # 0 = open at once.
    release_probe: float = 0.05
    release_slip_tolerance: float = 0.05
    # Fingers that closed further but stopped on the object again may have settled (the
    # object turned into the pads): probed once more, the giver loosened twice as far;
    # fingers that now stay hold it, and the handover goes on (perception re-locates an
    # object that moved in the new hand): taking an object back through a loosened giver
    # often drops it. False: taken back at once.
    release_reprobe: bool = True
    # Once the giver has loosened, the taker must carry this share of the object's weight
    # (the two wrists' force/torque sensors), or the giver takes it back. 0 = not weighed,
    # the default: with both hands closed on a rigid object the hands also push each other
    # through it, and a wrist's vertical force is not its share of the weight (measured on
    # the built-in benchmark: shares of -489 % to 46 % with a loosened giver, and every one of
    # the six grasp failures it called in 18 sessions was such a reading). Objects lighter
    # than release_min_weight (kg) are not weighed: the wrists' noise is their weight.
    release_load_share: float = 0.0
    release_min_weight: float = 0.03
    # A handover attempt that may have pushed the object in the holding hand (the taker's
    # fingers closed past or stopped before the grasp width, the release probe failed, the
    # reach collided) ends that plan: the holding hand tours its views again, registration
    # re-locates the object in it (hand pose from perception), and the planner plans anew.
    relocalize_after_disturbance: bool = True
    min_views_per_grasp: int = 1
    # Where a free arm waits (arm joints 1..7, rad): out of the way of the held object
    # (the robot's parked posture, which the planner assumes for the giver after a handover).
    rest_postures: dict = field(default_factory=lambda: {arm: rd.parked_posture(arm) for arm in rd.ARMS})


@dataclass
class SessionStats:
    state: State = State.IDLE
    regrasps: int = 0
    grasp_failures: int = 0
    views_captured: int = 0
    points_in_model: int = 0
    last_update_ratio: float = -1.0
    active_arm: str = ""
    detail: str = ""
    started_wall: float = field(default_factory=time.monotonic)
    grasp_sequence: list = field(default_factory=list)
    transitions: list = field(default_factory=list)
    failed_views: int = 0
    end_reason: str = ""                  # why the session ended (the last transition's detail)
    # The selector's latest estimate of the share of the model's hull surface still to see
    # (-1: no estimate, e.g. the paper's selector).
    predicted_unseen_fraction: float = -1.0
    # For the session report: every captured view {t, grasp (index in grasp_sequence), view
    # (sphere face), accepted, points_in_model}, every finish check {t, grasp, update_ratio,
    # views}, every grasp failure {t, arm, why}, every port call [activity, name, t0, t1].
    views: list = field(default_factory=list)
    finish_checks: list = field(default_factory=list)
    failures: list = field(default_factory=list)
    port_calls: list = field(default_factory=list)
    # Every taker closing {t, arm, expected, closed (rad), failure ("" when it held)}: how far
    # real closings fall from the planned grasp width, the data grasp_width_margin is set from.
    closings: list = field(default_factory=list)

    def elapsed(self) -> float:
        return time.monotonic() - self.started_wall


class ModelingSession:
    """One run of Algorithm 1. `run()` blocks; `cancel()` may come from any thread."""

    def __init__(self, config: SessionConfig, ports: Ports,
                 on_status: Callable[[SessionStats], None] = lambda s: None,
                 log: Callable[[str], None] = print):
        self.cfg = config
        self.on_status = on_status
        self.log = log
        self.stats = SessionStats(active_arm=config.initial_arm)
        self.ports = TimedPorts(ports, self.stats.port_calls, self.stats.elapsed)
        # Observer pictures (grasp index in grasp_sequence, RGB array) at the start and after
        # each handover; _save writes them beside the model.
        self.pictures: list[tuple[int, np.ndarray]] = []
        self.cancel_event = threading.Event()
        self.initial_grasp_truth: Optional[GraspSpec] = None
        self.saved: dict = {}
        self._disturbed = False    # the last handover attempt may have moved the object in the hand
        self._tour = (0, 0)        # views of the last tour (merged into the model, captured)

    # -- control ---------------------------------------------------------------------
    def cancel(self) -> None:
        self.cancel_event.set()

    def _check_cancel(self) -> None:
        if self.cancel_event.is_set():
            raise Cancelled("cancelled by request")

    def _enter(self, state: State, detail: str) -> None:
        s = self.stats
        if state in (State.DONE, State.GAVE_UP, State.ABORTED):
            s.end_reason = detail
        if state != s.state:
            s.transitions.append({"t": round(s.elapsed(), 3), "from": s.state.name, "to": state.name,
                                  "detail": detail})
            self.log(f"{s.state.name} -> {state.name}: {detail}")
        s.state, s.detail = state, detail
        self.on_status(s)

    def _detail(self, detail: str) -> None:
        self.stats.detail = detail
        self.on_status(self.stats)

    # -- the loop ----------------------------------------------------------------------
    def run(self) -> SessionStats:
        """Algorithm 1 of the paper: observe, check the finish, select the next grasp, re-grasp, until done."""
        cfg, s = self.cfg, self.stats
        try:
            self._enter(State.RESETTING, f"loading '{cfg.object}' into the {cfg.initial_arm} hand")
            self.initial_grasp_truth = self.ports.reset_sim(cfg.object, cfg.initial_arm, cfg.seed)
            self._check_cancel()
            self.ports.reset_model(cfg.initial_arm)
            # The object frame is the holding hand's frame at the first grasp.
            current = GraspSpec(arm=cfg.initial_arm, pose=np.eye(4),
                                width=self.initial_grasp_truth.width, id=0)
            history = [current]
            s.grasp_sequence.append(current.as_dict())
            self._picture()
            while True:
                self._observe(current)
                self._enter(State.CHECK_FINISH, "computing the update ratio")
                fc = self.ports.check_finish(cfg.update_ratio_threshold)
                s.last_update_ratio, s.points_in_model = fc.update_ratio, fc.model_voxels
                s.finish_checks.append({"t": round(s.elapsed(), 3), "grasp": len(s.grasp_sequence) - 1,
                                        "update_ratio": float(fc.update_ratio), "views": s.views_captured})
                registered, captured = self._tour
                if len(history) > 1 and registered == 0:
                    # No view of this grasp agreed with the model: the object moved in the
                    # taking hand (it pivots when the giver lets go), its pose there is lost,
                    # and u (nothing merged, nothing new) would end the session as if done.
                    raise ObjectLost(f"the object moved in the {current.arm} hand at the handover: none of "
                                     f"its {captured} views registered with the model (u = "
                                     f"{fc.update_ratio:.4f} says nothing); the model keeps what the earlier "
                                     f"grasps saw")
                rule = finish.rule_for(cfg.selector, cfg.finish_rule)
                r = cfg.update_ratio_threshold
                done_note = f" after {s.regrasps} re-grasps"
                if rule == "update_ratio":
                    d = finish.measured(fc.update_ratio, r, s.regrasps)
                    if d.finished:
                        self._enter(State.DONE, d.reason + " (Algorithm 3)" + done_note)
                        break
                if s.regrasps >= cfg.max_regrasps:
                    d = finish.without_regrasp(fc.update_ratio, r, s.regrasps,
                                               f"the re-grasp limit {cfg.max_regrasps} is reached",
                                               s.predicted_unseen_fraction if rule == "prediction" else -1.0)
                    if d.finished:
                        self._enter(State.DONE, d.reason + done_note)
                    else:
                        self._enter(State.GAVE_UP, f"re-grasp limit {cfg.max_regrasps} reached "
                                                   f"(update ratio {fc.update_ratio:.4f})")
                    break
                self._check_cancel()
                self._enter(State.PLAN_NEXT_GRASP, f"u = {fc.update_ratio:.4f}; selecting the next grasp "
                                                   f"({cfg.selector})")
                new, done, reason, best = None, False, "", -1.0
                # When every candidate of a plan fails (grasp failures, a reach that collides),
                # the object is still in the holding hand: plan again with fresh candidates.
                for attempt in range(cfg.replans + 1):
                    if attempt:
                        self._check_cancel()
                        if self._disturbed:
                            located = self._observe(current, relocalize=True)
                            history = [located if h is current else h for h in history]
                            current, self._disturbed = located, False
                        self._enter(State.PLAN_NEXT_GRASP, f"every candidate failed; planning again "
                                                           f"({attempt}/{cfg.replans}, {cfg.selector})")
                    plans, reason, unseen = self.ports.plan_next_grasp(current, history, cfg.selector,
                                                                       cfg.seed + 1000 * len(history) + 97 * attempt)
                    if unseen >= 0.0:
                        s.predicted_unseen_fraction = unseen
                    if not plans:
                        break
                    if rule == "prediction":
                        d = finish.predicted(fc.update_ratio, r, s.regrasps,
                                             [p.predicted_update_ratio for p in plans])
                        best = max(best, d.best_predicted)
                        if d.finished:
                            self._enter(State.DONE, f"{d.reason} ({cfg.selector} prediction){done_note}")
                            done = True
                            break
                        if s.regrasps:
                            self.log(f"not finished: {d.reason}")
                    new = self._handover(current, plans)
                    if new is not None:
                        break
                if done:
                    break
                if new is None:
                    if attempt == 0 and not plans:
                        why = f"no grasp candidate left on the observation graph: {reason}"
                    elif not plans:
                        why = (f"every handover candidate failed ({s.grasp_failures} grasp failures); "
                               f"planning again found none: {reason}")
                    else:
                        why = f"every handover candidate failed in {attempt + 1} plans ({s.grasp_failures} grasp failures)"
                    d = finish.without_regrasp(fc.update_ratio, r, s.regrasps, why,
                                               s.predicted_unseen_fraction if rule == "prediction" else -1.0)
                    if d.finished:
                        extra = f"; the best candidate predicted {best:.4f}" if best >= 0.0 else ""
                        self._enter(State.DONE, d.reason + extra + done_note)
                    else:
                        self._enter(State.GAVE_UP, why)
                    break
                current = new
                history.append(new)
                s.grasp_sequence.append(new.as_dict())
                self._picture()
        except Cancelled as e:
            self._enter(State.ABORTED, str(e))
        except PortError as e:
            self._enter(State.ABORTED, f"fault: {e}")
        except ObjectLost as e:
            self._enter(State.ABORTED, f"object lost: {e}")
        except Exception as e:  # a bug must still end the session cleanly
            self._enter(State.ABORTED, f"internal error: {type(e).__name__}: {e}")
        finally:
            self._save()
        return s

    def _observe(self, grasp: GraspSpec, relocalize: bool = False) -> GraspSpec:
        """Tour the views of the holding hand; returns the grasp, with the hand's pose as
        registration re-located it when `relocalize` (the object may have moved in it)."""
        s = self.stats
        self._enter(State.OBSERVE, f"planning views for the {grasp.arm} hand"
                    + (" (re-locating the object in it)" if relocalize else ""))
        self._check_hold(grasp.arm, "before the view tour")  # the giver's retreat may knock it out
        views = self.ports.plan_views(grasp)
        if len(views) < self.cfg.min_views_per_grasp:
            raise PortError(f"only {len(views)} reachable views for the {grasp.arm} hand")
        captured, registered, located, pose = 0, 0, not relocalize, None
        for k, view in enumerate(views):
            self._check_cancel()
            self._detail(f"view {k + 1}/{len(views)} (sphere face {view.index})")
            motion = self.ports.move(view.joint_names, view.positions)
            if not motion.ok:
                s.failed_views += 1
                self.log(f"view {view.index} skipped: {motion.message}")
                continue
            self._check_cancel()
            added = self.ports.capture_and_add(object_may_have_moved=not located)
            s.points_in_model = added.points_in_model
            registered += int(added.accepted)
            if added.accepted and added.hand_in_object is not None:
                located, pose = True, np.asarray(added.hand_in_object, float)
            s.views_captured += 1
            captured += 1
            s.views.append({"t": round(s.elapsed(), 3), "grasp": len(s.grasp_sequence) - 1, "view": int(view.index),
                            "accepted": bool(added.accepted), "points_in_model": int(added.points_in_model)})
            self.on_status(s)
        self._tour = (registered, captured)
        if captured == 0:
            raise PortError(f"no view of the {grasp.arm} hand could be captured")
        self._check_hold(grasp.arm, "during the view tour")
        if not relocalize:
            return grasp
        if pose is None:
            self.log(f"the object could not be re-located in the {grasp.arm} hand (no view registered); "
                     f"planning from its last pose")
            return grasp
        d = np.linalg.inv(np.asarray(grasp.pose, float)) @ pose
        angle = np.degrees(rotation_angle(d))
        self._detail(f"object re-located in the {grasp.arm} hand: moved {np.linalg.norm(d[:3, 3]) * 1000:.1f} mm "
                     f"/ {angle:.1f} deg")
        return replace(grasp, pose=pose, id=0)     # id 0: a pose the planner did not issue

    def _check_hold(self, arm: str, when: str) -> None:
        """Re-command the holding fingers closed: ending fully closed means the object fell."""
        hold = self.ports.gripper(arm, self.cfg.gripper_closed)
        if abs(hold.measured_position - self.cfg.gripper_closed) < self.cfg.grasp_failure_tolerance:
            raise ObjectLost(f"the object slipped out of the {arm} hand {when}")

    @staticmethod
    def _subset(plan: Handover, positions: Sequence[float], prefixes: Sequence[str]):
        """The joints of a plan posture whose names start with one of prefixes."""
        pairs = [(n, p) for n, p in zip(plan.joint_names, positions) if n.startswith(tuple(prefixes))]
        return [n for n, _ in pairs], [p for _, p in pairs]

    def park(self, arm: str) -> None:
        """Move a free arm to its rest posture; a failure here is logged, not fatal."""
        names = [f"arm_{arm}_{i}_joint" for i in range(1, 8)]
        m = self.ports.move(names, self.cfg.rest_postures[arm], allow_contact=True)
        if not m.ok:
            self.log(f"parking the {arm} arm failed: {m.message}")

    def _handover(self, current: GraspSpec, plans: Sequence[Handover]) -> Optional[GraspSpec]:
        """Try the ranked handovers in order; a grasp failure moves on to the next.

        Motions go one arm at a time (giver with the head, then taker), so two arms never
        sweep through each other on the way; backing off after a failure may touch."""
        cfg, s = self.cfg, self.stats
        giver = current.arm
        for k, plan in enumerate(plans):
            self._check_cancel()
            taker = plan.grasp.arm
            if taker == giver:
                self.log(f"handover plan {k} skipped: receiving arm equals holding arm")
                continue
            self._enter(State.HANDOVER, f"candidate {k + 1}/{len(plans)}: {giver} -> {taker}")
            self._must(self.ports.gripper(taker, cfg.gripper_open), f"opening the {taker} gripper")
            giver_part = self._subset(plan, plan.handover, (f"arm_{giver}_", "head_"))
            taker_approach = self._subset(plan, plan.approach, (f"arm_{taker}_",))
            taker_grasp = self._subset(plan, plan.handover, (f"arm_{taker}_",))
            m = self.ports.move(*giver_part)
            if not m.ok:
                self.log(f"bringing the object to handover {k} failed: {m.message}")
                continue
            m = self.ports.move(*taker_approach)
            if not m.ok:
                self.log(f"approach of candidate {k} failed: {m.message}")
                self.park(taker)
                continue
            m = self.ports.move(*taker_grasp)
            if not m.ok:
                self.log(f"reaching grasp {k} failed: {m.message}")
                self.ports.move(*taker_approach, allow_contact=True)
                self.park(taker)
                if self._disturbing(m.collision):
                    return None
                continue
            # Paper Sec. V: command the fingers fully closed; ending near the command
            # means nothing is between them.
            g = self.ports.gripper(taker, cfg.gripper_closed)
            why = self._grasp_failure(g, plan.expected_gripper_position)
            pushed = why is not None and g.ok and not self._closed_on_nothing(g.measured_position)
            if why is None:
                why = self._release_probe(giver, taker, g.measured_position)
                pushed = why is not None
            s.closings.append({"t": round(s.elapsed(), 3), "arm": taker,
                               "expected": round(float(plan.expected_gripper_position), 4),
                               "closed": round(float(g.measured_position), 4), "failure": why or ""})
            if why is not None:
                s.grasp_failures += 1
                s.failures.append({"t": round(s.elapsed(), 3), "arm": taker, "why": why})
                self._detail(f"grasp failure with candidate {k + 1} ({why})")
                self.log(f"grasp failure: {taker} hand, {why}")
                self.ports.gripper(taker, cfg.gripper_open)
                self.ports.move(*taker_approach, allow_contact=True)
                self.park(taker)
                # A taker that missed can knock the object out of the giver's hand: that is
                # an object lost, not a grasp left to plan.
                self._check_hold(giver, f"after a failed handover attempt (candidate {k + 1})")
                if self._disturbing(pushed):
                    return None
                continue
            self._must(self.ports.gripper(giver, cfg.gripper_open), f"opening the {giver} gripper")
            # The taker alone holds it now: fingers that close further let it go.
            self._check_hold(taker, f"when the {giver} hand let go")
            self.stats.points_in_model = self.ports.commit_grasp(taker)
            m = self.ports.move(*self._subset(plan, plan.retreat, (f"arm_{giver}_",)), allow_contact=True)
            if not m.ok:
                self.log(f"retreat after handover failed: {m.message}")
            self.park(giver)
            s.regrasps += 1
            s.active_arm = taker
            self._detail(f"handover {s.regrasps} done: {taker} hand holds the object")
            return plan.grasp
        return None

    def _disturbing(self, pushed: bool) -> bool:
        """A failed attempt that touched the object ends the plan when re-locating is on: its
        other candidates were planned for where the object was."""
        if pushed and self.cfg.relocalize_after_disturbance:
            self._disturbed = True
            self.log("the object may have moved in the holding hand: re-locating it before planning again")
            return True
        return False

    def _closed_on_nothing(self, position: float) -> bool:
        return abs(position - self.cfg.gripper_closed) < self.cfg.grasp_failure_tolerance

    @property
    def _closing_sign(self) -> float:
        return 1.0 if self.cfg.gripper_closed > self.cfg.gripper_open else -1.0

    def _grasp_failure(self, g: GripperResult, expected: float) -> Optional[str]:
        """Why the taker's closing failed, or None: the fingers closed on nothing, closed
        far past the grasp width (an edge at most), or stopped far before it (blocked
        before reaching the object where the plan put it)."""
        cfg, sign = self.cfg, self._closing_sign
        pos = g.measured_position
        if not g.ok:
            return f"gripper error: {g.message}"
        if self._closed_on_nothing(pos):
            return f"fingers closed on nothing ({pos:.3f} rad)"
        if sign * (pos - expected) > cfg.grasp_width_margin:
            return f"fingers closed past the grasp width ({pos:.3f} rad, expected {expected:.3f})"
        if sign * (expected - pos) > cfg.grasp_early_margin:
            return f"fingers blocked before the grasp width ({pos:.3f} rad, expected {expected:.3f})"
        return None

    def _release_probe(self, giver: str, taker: str, taker_position: float) -> Optional[str]:
        """Let go in two steps: the giver opens a little past its hold, then the taker's
        fingers are re-closed; fingers that close further did not hold the object, and the
        giver closes again on it (ObjectLost if it is gone from both hands). Returns why the
        taker's grasp failed, or None when the taker holds the object."""
        cfg = self.cfg
        if cfg.release_probe <= 0:
            return None
        hold = self.ports.gripper(giver, cfg.gripper_closed)
        if not hold.ok or self._closed_on_nothing(hold.measured_position):
            return None     # nothing to probe with; the full release decides (and reports)
        self.ports.gripper(giver, self._loosened(hold.measured_position, cfg.release_probe))
        t = self.ports.gripper(taker, cfg.gripper_closed)
        if self._stayed(t.measured_position, taker_position):
            return self._taken_back_unless_carried(giver, taker)
        if cfg.release_reprobe and not self._closed_on_nothing(t.measured_position):
            self.ports.gripper(giver, self._loosened(hold.measured_position, 2.0 * cfg.release_probe))
            t2 = self.ports.gripper(taker, cfg.gripper_closed)
            if self._stayed(t2.measured_position, t.measured_position):
                self.log(f"the {taker} fingers settled from {taker_position:.3f} to {t.measured_position:.3f} rad "
                         f"when the {giver} hand loosened its grip, and held when it loosened further")
                return self._taken_back_unless_carried(giver, taker)
            t = t2
        self._take_back(giver)
        return (f"the {taker} fingers closed from {taker_position:.3f} to {t.measured_position:.3f} rad when "
                f"the {giver} hand loosened its grip: not held; the {giver} hand took it back")

    def _take_back(self, giver: str) -> None:
        """The giver closes on the object again, as firmly as it held it (the same command)."""
        back = self.ports.gripper(giver, self.cfg.gripper_closed)
        if self._closed_on_nothing(back.measured_position):
            raise ObjectLost(f"the object slipped out of both hands when the {giver} hand loosened its grip")

    def _taken_back_unless_carried(self, giver: str, taker: str) -> Optional[str]:
        """With the giver loosened, who carries the object's weight? The two wrists share it;
        a taker carrying less than release_load_share of it does not hold the object, whatever
        its fingers say (they can stop on an edge that gives way). None: the taker carries it."""
        cfg = self.cfg
        weigh = getattr(self.ports, "wrist_loads", None)
        if weigh is None or cfg.release_load_share <= 0:
            return None
        try:
            loads = weigh()
        except (PortError, AttributeError) as e:
            self.log(f"release: the wrists could not be read ({e}); the fingers decide")
            return None
        if not loads or taker not in loads or giver not in loads:
            return None
        total = float(loads[taker]) + float(loads[giver])
        if not np.isfinite(total) or total < cfg.release_min_weight:
            return None
        share = float(loads[taker]) / total
        if share >= cfg.release_load_share:
            self.log(f"the {taker} wrist carries {share:.0%} of the object's {total * 1000:.0f} g")
            return None
        self._take_back(giver)
        return (f"the {taker} wrist carries {share:.0%} of the object's {total * 1000:.0f} g when the {giver} hand "
                f"loosened its grip (< {cfg.release_load_share:.0%}): not held; the {giver} hand took it back")

    def _stayed(self, position: float, before: float) -> bool:
        """The taker's fingers, re-closed, still stop on the object near where they were."""
        return (not self._closed_on_nothing(position)
                and self._closing_sign * (position - before) <= self.cfg.release_slip_tolerance)

    def _loosened(self, position: float, by: float) -> float:
        """A hold `by` rad more open, within the gripper's range."""
        cfg = self.cfg
        lo, hi = min(cfg.gripper_open, cfg.gripper_closed), max(cfg.gripper_open, cfg.gripper_closed)
        return min(max(position - self._closing_sign * by, lo), hi)

    @staticmethod
    def _must(result: GripperResult, what: str) -> None:
        if not result.ok:
            raise PortError(f"{what}: {result.message}")

    def _picture(self) -> None:
        """The observer's picture of the grasp just made (the last of grasp_sequence); a port
        without pictures, or one that fails, costs the report a picture, never the session."""
        render = getattr(self.ports, "render_observer", None)
        if render is None:
            return
        try:
            self.pictures.append((len(self.stats.grasp_sequence) - 1, np.asarray(render(), np.uint8)))
        except (PortError, AttributeError, ValueError) as e:
            self.log(f"no observer picture of grasp {len(self.stats.grasp_sequence) - 1}: {e}")

    def _save_pictures(self) -> None:
        """grasps/grasp_<k>.png in the output directory; each grasp_sequence entry names its picture."""
        from pathlib import Path

        from PIL import Image
        out = Path(self.cfg.output_dir) / "grasps"
        for k, rgb in self.pictures:
            out.mkdir(parents=True, exist_ok=True)
            Image.fromarray(rgb).save(out / f"grasp_{k}.png")
            self.stats.grasp_sequence[k]["picture"] = f"grasps/grasp_{k}.png"

    def _save(self) -> None:
        """Save whatever the model holds, whatever the outcome."""
        if not self.cfg.output_dir:
            return
        try:
            self._save_pictures()
        except (OSError, ValueError) as e:
            self.log(f"saving the observer pictures failed: {e}")
        try:
            cloud, mesh, points = self.ports.save_model(self.cfg.output_dir)
            self.saved = {"model": cloud, "mesh": mesh, "points": points}
        except Exception as e:  # the summary still gets written by the caller
            self.saved = {"error": str(e)}
            self.log(f"saving the model failed: {e}")
