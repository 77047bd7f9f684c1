"""The recorded contract of a perception session, and its replay (ROS-free).

The node publishes, for every request it serves that changes the model:

* ``/regrasp/perception/view_cloud`` (sensor_msgs/PointCloud2): each AddView cloud exactly
  as received (its own frame and stamp);
* ``/regrasp/perception/view_joint_state`` (sensor_msgs/JointState): that request's joint
  state, with header.stamp set to the cloud's stamp;
* ``/regrasp/perception/events`` (std_msgs/String, JSON): one object per operation, in
  the order served, numbered by "seq": reset (arm, hand_in_object, the full perception
  config), add_view (cloud stamp, frame, camera pose, whether the executive said the
  object may have moved in the hand -- that widens the registration's bounds -- and the
  online verdict) and commit_grasp (handover joint state, new arm).

A bag holding these three topics (and /robot_description) is enough to rebuild the model
offline through the same ModelBuilder calls, in the same order.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

VIEW_CLOUD_TOPIC = "/regrasp/perception/view_cloud"
VIEW_JOINT_STATE_TOPIC = "/regrasp/perception/view_joint_state"
EVENTS_TOPIC = "/regrasp/perception/events"
ROBOT_DESCRIPTION_TOPIC = "/robot_description"
RECORDED_TOPICS = (VIEW_CLOUD_TOPIC, VIEW_JOINT_STATE_TOPIC, EVENTS_TOPIC, ROBOT_DESCRIPTION_TOPIC)
FORMAT_VERSION = 1


def reset_event(seq: int, holding_arm: str, hand_in_object: np.ndarray, config_flat: dict) -> dict:
    return {"event": "reset", "version": FORMAT_VERSION, "seq": seq, "holding_arm": holding_arm,
            "hand_in_object": np.asarray(hand_in_object, float).tolist(), "config": config_flat}


def add_view_event(seq: int, view: int, stamp_ns: int, frame_id: str, camera_pose: np.ndarray | None,
                   accepted: bool, points_in_model: int, object_may_have_moved: bool = False) -> dict:
    return {"event": "add_view", "seq": seq, "view": view, "stamp_ns": int(stamp_ns), "frame_id": frame_id,
            "camera_pose": None if camera_pose is None else np.asarray(camera_pose, float).tolist(),
            "accepted": bool(accepted), "points_in_model": int(points_in_model),
            "object_may_have_moved": bool(object_may_have_moved)}


def commit_event(seq: int, joint_names, positions, new_arm: str, success: bool) -> dict:
    return {"event": "commit_grasp", "seq": seq, "joint_names": list(joint_names),
            "positions": [float(p) for p in positions], "new_arm": new_arm, "success": bool(success)}


def dumps(event: dict) -> str:
    return json.dumps(event, separators=(",", ":"))


def loads(text: str) -> dict:
    ev = json.loads(text)
    if not isinstance(ev, dict) or "event" not in ev or "seq" not in ev:
        raise ValueError("not a perception event (needs 'event' and 'seq')")
    return ev


@dataclass
class RecordedView:
    stamp_ns: int
    frame_id: str
    points: np.ndarray
    colors: np.ndarray | None


@dataclass
class RecordedJointState:
    stamp_ns: int
    names: list
    positions: np.ndarray


@dataclass
class ReplayReport:
    views: int = 0
    accepted: int = 0
    commits: int = 0
    resets: int = 0
    mismatches: list = field(default_factory=list)   # online vs offline verdicts that differ
    messages: list = field(default_factory=list)


class Follower:
    """A recorded session re-run as its messages come (a `ros2 bag play` of a session bag
    into a fresh perception node), with the same calls as `replay`, in seq order.

    An add_view waits for its cloud and joint state (other topics, which may arrive a
    little later); with complete=True (every message is already there) one whose data is
    missing is skipped and named in the report instead."""

    def __init__(self, make_builder: Callable[[dict], object],
                 on_view: Callable[[dict, object, object, object], None] | None = None, complete: bool = False):
        self.make_builder, self.on_view, self.complete = make_builder, on_view, complete
        self.builder = None
        self.report = ReplayReport()
        self.views: list[RecordedView] = []
        self.joint_states: list[RecordedJointState] = []
        self._events: list[dict] = []
        self._vi = self._ji = 0

    def add_view(self, view: RecordedView) -> list:
        self.views.append(view)
        return self.advance()

    def add_joint_state(self, js: RecordedJointState) -> list:
        self.joint_states.append(js)
        return self.advance()

    def add_event(self, ev: dict) -> list:
        self.queue_event(ev)
        return self.advance()

    def queue_event(self, ev: dict) -> None:
        """Take an event without applying anything yet (advance() does)."""
        self._events.append(ev)
        self._events.sort(key=lambda e: e["seq"])

    def drop_pending(self) -> None:
        self._events.clear()

    @property
    def pending(self) -> int:
        """Events waiting for their data."""
        return len(self._events)

    def advance(self) -> list:
        """Apply the events whose data is here, in seq order; the applied ones."""
        done = []
        while self._events:
            ev = self._events[0]
            if ev["event"] == "add_view" and not self._apply_view(ev):
                break
            self._events.pop(0)
            if ev["event"] == "reset":
                self.builder = self.make_builder(ev.get("config", {}))
                self.builder.reset(ev["holding_arm"], np.asarray(ev["hand_in_object"], float))
                self.report.resets += 1
            elif ev["event"] == "commit_grasp" and self.builder is not None and ev.get("success", True):
                self.builder.commit_grasp(ev["joint_names"], ev["positions"], ev["new_arm"])
                self.report.commits += 1
            done.append(ev)
        return done

    def _apply_view(self, ev: dict) -> bool:
        """Apply one add_view; False while its cloud or joint state has not arrived."""
        stamp = int(ev["stamp_ns"])
        k = _next_with_stamp(self.views, self._vi, stamp)
        m = _next_with_stamp(self.joint_states, self._ji, stamp)
        if k is None or m is None:
            if not self.complete:
                return False
            self.report.messages.append(f"event {ev['seq']}: no recorded cloud/joint state with stamp {stamp}")
            return True
        v, j = self.views[k], self.joint_states[m]
        self._vi, self._ji = k + 1, m + 1
        if self.builder is None:
            self.report.messages.append(f"event {ev['seq']}: add_view before any reset (skipped)")
            return True
        cam = None if ev.get("camera_pose") is None else np.asarray(ev["camera_pose"], float)
        if ev.get("object_may_have_moved"):
            self.builder.suspect_object_moved()
        before = self.builder.hand_in_object() if self.on_view is not None else None
        r = self.builder.add_view(v.points, v.colors, v.frame_id, j.names, j.positions, cam)
        if self.on_view is not None:
            self.on_view(ev, j, before, r)
        self.report.views += 1
        self.report.accepted += int(r.accepted)
        if "accepted" in ev and bool(ev["accepted"]) != r.accepted:
            self.report.mismatches.append(f"view {ev.get('view')}: online accepted={ev['accepted']}, "
                                          f"offline accepted={r.accepted} ({r.message})")
        return True


def replay(events: Iterable[dict], views: list[RecordedView], joint_states: list[RecordedJointState],
           make_builder: Callable[[dict], object],
           on_view: Callable[[dict, object, object, object], None] | None = None) -> tuple[object, ReplayReport]:
    """Re-run a session: events in seq order; the k-th add_view takes the next recorded
    cloud and joint state with its stamp. make_builder(config_flat) returns a ModelBuilder
    (called at each reset, so the recorded configuration is the one replayed).
    on_view(event, joint_state, hand_in_object_before, result), after each replayed view:
    what an evaluation of the object frame's tracking needs."""
    f = Follower(make_builder, on_view, complete=True)
    f.views, f.joint_states = list(views), list(joint_states)
    for ev in sorted(events, key=lambda e: e["seq"]):
        f.add_event(ev)
    return f.builder, f.report


def _next_with_stamp(items, start: int, stamp: int):
    """Index of the first item at or after start with this stamp (recording order)."""
    for k in range(start, len(items)):
        if items[k].stamp_ns == stamp:
            return k
    for k in range(0, start):  # tolerate reordering across topics
        if items[k].stamp_ns == stamp:
            return k
    return None
