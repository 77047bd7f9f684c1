"""Handover motions: for one edge of the observation graph, the postures and motions of a
handover (the taker's approach and its last stretch in, its closing, the giver's opening,
backing off and way to its parking posture), every motion collision-checked along the
joint-space line the executive drives. Separate from the next-grasp search (core/planner.py),
which asks it about the candidates in the order it ranks them.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from regrasp_common.core.robot import ARM_JOINTS, PARKED

from .graph import Node, ObservationGraph


@dataclasses.dataclass
class HandoverPlanData:
    node: Node
    joint_names: list[str]
    handover: np.ndarray        # positions for joint_names
    approach: np.ndarray
    retreat: np.ndarray
    expected_gripper_position: float
    q_handover: np.ndarray      # full reduced q (internal)
    predicted_update_ratio: float = -1.0   # the selector's estimate for this grasp (-1: none)
    # The selector's estimate of the hull surface still to see (same for every plan of a call; -1: none).
    predicted_unseen_fraction: float = -1.0
    # The opened giver, or its first stretch out, touches the object the taker holds (the
    # robot still checked).
    release_touches: bool = False


class HandoverMotionPlanner:
    """Motions of a handover on the robot's collision model (one per planner)."""

    def __init__(self, robot, kin, collision, grippers: dict, joint_names: list[str], approach_distance: float):
        self.robot, self.kin, self.collision, self.grippers = robot, kin, collision, grippers
        self.joint_names = list(joint_names)
        self.approach_distance = approach_distance

    # Joint-space step (rad) between collision checks along a motion: the sim (and a joint
    # trajectory controller) moves along straight lines in joint space.
    PATH_STEP = 0.04
    # Finer where the hands meet (the taker's last stretch in, the giver's first out): a
    # 0.04 rad step moves a fingertip about 25 mm, more than a finger is thick.
    NEAR_STEP = 0.01
    # Clearance (m) the held object gets against the other hand's motions to and from the
    # handover (model, registration and slip errors): a hand that sweeps into the object
    # shoves it in the holding hand, and the planned grasp no longer fits.
    PATH_OBJECT_MARGIN = 0.012

    def path_clear(self, qa: np.ndarray, qb: np.ndarray, attached, skip_start: float = 0.0,
                    skip_end: float = 0.0, step: float | None = None, hands_apart: bool = True) -> bool:
        """No collision (self, held object) along the joint-space line qa -> qb, sampled
        every `step` (PATH_STEP); in the first/last fractions `skip_start`/`skip_end`, where
        the hand is meant to touch the object, only the robot itself is checked (a fingertip
        that meets the other hand's stops the motion: the sim's code -4). `hands_apart`:
        the hands also keep the hand clearance (the giver's way out, driven with contact
        allowed, need not)."""
        qa, qb = np.asarray(qa, float), np.asarray(qb, float)
        n = max(int(np.ceil(float(np.max(np.abs(qb - qa))) / (step or self.PATH_STEP))), 1)
        for k in range(n + 1):
            s = k / n
            q = qa + s * (qb - qa)
            if s < skip_start or s > 1.0 - skip_end:
                if self.collision.self_collisions(q, first_only=True, hands_apart=hands_apart):
                    return False
            elif self.collision.in_collision(q, attached, hands_apart=hands_apart):
                return False
        return True

    def closes_clear(self, q: np.ndarray, arm: str, width: float) -> bool:
        """The hand closes from open to `width` without meeting the other hand."""
        gm = self.grippers[arm]
        j = self.robot.q_index(gm.joint)
        q = q.copy()
        for g in np.linspace(gm.open_position, gm.position_for_width(width), 5):
            q[j] = g
            if self.collision.self_collisions(q, first_only=True):
                return False
        return True

    @staticmethod
    def inflated(points: np.ndarray, margin: float) -> np.ndarray:
        c = points.mean(axis=0)
        d = points - c
        r = np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        return points + margin * d / r

    def held(self, arm: str, pose: np.ndarray, hull_points: np.ndarray, margin: float = 0.0):
        gm = self.grippers[arm]
        pts = self.inflated(hull_points, margin) if margin > 0 else hull_points
        return [self.collision.attach(gm.hand_frame, pts, gm.hand_links, np.linalg.inv(pose))]

    def backed_off(self, arm: str, q: np.ndarray, attached, hands_apart: bool = True):
        """Configurations with hand `arm` backed off along its fingers (open), collision-free:
        the full back-off first, shorter ones and other IK branches (the arm is redundant)
        after."""
        gm = self.grippers[arm]
        T = self.robot.hand_pose(q, arm)
        q = q.copy()
        q[self.robot.q_index(gm.joint)] = gm.open_position
        d = self.approach_distance
        qi = self.kin.arm_q[arm]
        for dist in (d, 0.6 * d, 0.35 * d):
            off = np.eye(4)
            off[:3, 3] = -gm.approach_axis * dist
            for attempt in range(4):
                q0 = q.copy()
                if attempt:
                    rng = np.random.default_rng(attempt)
                    q0[qi] = np.clip(q[qi] + rng.normal(0, 0.4, len(qi)), self.robot.lower[qi], self.robot.upper[qi])
                res = self.kin.hand_ik(arm, T @ off, q0, restarts=2 if attempt else 0, seed=attempt)
                if res.success and not self.collision.in_collision(res.q, attached, hands_apart=hands_apart):
                    yield res.q

    def near(self, arm: str, pose: np.ndarray, hull_points: np.ndarray, skin_geom, wall: bool):
        """The object held by `arm` as the other hand meets it near `wall` grasps: its skin
        (a fingertip there is inside the hull), else its hull."""
        if wall and skin_geom is not None:
            gm = self.grippers[arm]
            return [self.collision.attach_geometry(gm.hand_frame, skin_geom, gm.hand_links, np.linalg.inv(pose))]
        return self.held(arm, pose, hull_points)

    def retreat(self, arm: str, q_rel: np.ndarray, first_out, to_park) -> np.ndarray | None:
        """The giver's backed-off posture: its first stretch out clear of the robot and of
        `first_out`, its way on to the parking posture clear of `to_park` (None: unchecked)."""
        for cand in self.backed_off(arm, q_rel, first_out, hands_apart=False):
            if not self.path_clear(q_rel, cand, first_out, skip_start=0.15, step=self.NEAR_STEP, hands_apart=False):
                continue
            if to_park is not None:
                q_park = cand.copy()
                for j in ARM_JOINTS[arm]:
                    q_park[self.robot.q_index(j)] = PARKED.get(j, 0.0)
                if not self.path_clear(cand, self.robot.clipped(q_park), to_park, hands_apart=False):
                    continue
            return cand
        return None

    def plan(self, graph: ObservationGraph, giver: Node, receiver: Node,
                       hull_points: np.ndarray, q_now: np.ndarray | None = None,
                       check_paths: str = "all", skin_geom=None) -> HandoverPlanData | None:
        """Handover, approach and retreat postures for one edge.

        The executive moves one arm at a time along joint-space lines: the taker from where
        it waits now (open) to the approach posture, then in along its fingers to the
        handover; it closes; the giver opens, backs off along its own fingers to the retreat
        posture and parks. `check_paths`:

        - "all": each of those motions is checked for collisions along the way (the taker's
          against the object held by the giver, inflated by PATH_OBJECT_MARGIN except on the
          last stretch in; the giver's against the object held by the taker), the taker's
          closing and the opened giver against the other hand; the opened giver and its first
          stretch out may touch the object the taker holds, when nothing else fits (reported
          in `release_touches`);
        - "robot": the taker's motions and the giver's first stretch out against the other
          arm only (the object ignored); the giver's way to its parking posture, which the
          executive drives with contact allowed, unchecked;
        - "none": the postures alone."""
        e = graph.edge(giver.index, receiver.index)
        if e is None:
            return None
        objects = check_paths == "all"
        paths = check_paths in ("all", "robot")
        qh = np.array(e.q, float)
        names = self.joint_names
        gr, gg = self.grippers[receiver.arm], self.grippers[giver.arm]
        qh[self.robot.q_index(gr.joint)] = gr.open_position      # the taker arrives open
        # Near a wall grasp the hull is no stand-in for the object: the skin instead.
        giver_near = self.near(giver.arm, giver.pose, hull_points, skin_geom, receiver.wall) if objects else []
        qa = None
        if paths:
            wide = self.held(giver.arm, giver.pose, hull_points, self.PATH_OBJECT_MARGIN) if objects else []
            q_start = qh.copy()
            if q_now is not None:
                ti = self.kin.arm_q[receiver.arm]
                q_start[ti] = self.robot.clipped(q_now)[ti]
            if self.closes_clear(qh, receiver.arm, receiver.width):
                for cand in self.backed_off(receiver.arm, qh, giver_near):
                    if self.path_clear(q_start, cand, wide) and \
                            self.path_clear(cand, qh, giver_near, skip_end=0.15, step=self.NEAR_STEP):
                        qa = cand
                        break
        else:
            qa = next(self.backed_off(receiver.arm, qh, giver_near), None)
        if qa is None:
            return None
        # The taker holds it now (fingers at the grasp width) and the giver opens.
        q_rel = qh.copy()
        q_rel[self.robot.q_index(gr.joint)] = gr.position_for_width(receiver.width)
        q_rel[self.robot.q_index(gg.joint)] = gg.open_position
        held_by_taker = self.near(receiver.arm, receiver.pose, hull_points, skin_geom, giver.wall) \
            if objects else []
        qr, release_touches = None, False
        if paths:
            # The opening fingers hit the taker's hand (no way out: the retreat's first step
            # below fails) or push the object it holds.
            release_touches = objects and bool(self.collision.attached_collisions(q_rel, held_by_taker))
            wide = self.held(receiver.arm, receiver.pose, hull_points, self.PATH_OBJECT_MARGIN) if objects else None
            qr = self.retreat(giver.arm, q_rel, held_by_taker, wide)
            if qr is None and objects:
                # A wide giver grasp's open fingers may brush the object on their way out (the
                # sim's reset grasp of a mug leaves 4 mm a side): the taker holds it by then, so
                # that stretch is then checked against the taker's arm only.
                qr = self.retreat(giver.arm, q_rel, [], wide)
                release_touches = release_touches or qr is not None
        else:
            qr = next(self.backed_off(giver.arm, q_rel, held_by_taker, hands_apart=False), None)
        if qr is None:
            return None
        return HandoverPlanData(receiver, names, np.array(self.robot.positions(qh, names)),
                                np.array(self.robot.positions(qa, names)),
                                np.array(self.robot.positions(qr, names)),
                                gr.position_for_width(receiver.width), qh, release_touches=release_touches)
