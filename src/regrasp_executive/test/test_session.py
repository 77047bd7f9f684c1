"""The Algorithm-1 state machine's branches, driven through its Ports protocol.

ScriptedPorts stands in for the three other nodes so each branch (finish, grasp
failure and retry, no candidate, cancel, a dead peer) can be forced; the whole graph
with the real nodes is exercised by test_end_to_end.py.
"""
import numpy as np
import pytest

from regrasp_executive.core.session import (FinishCheck, GraspSpec, GripperResult, Handover, ModelingSession,
                                            Motion, PortError, SessionConfig, State, View, ViewAdded)


class ScriptedPorts:
    def __init__(self, update_ratios, plans_per_call, gripper_close_positions, fail_on=None,
                 drop_on_release=False, slip_on_loosen=0, settle_on_loosen=(), knock_out_on_miss=False):
        self.drop_on_release = drop_on_release
        # A taker closing on nothing knocks the object out of the giver's hand.
        self.knock_out_on_miss = knock_out_on_miss
        # Successive loosenings move the taker's fingers to these positions (still on the object).
        self.settle_on_loosen = list(settle_on_loosen)
        # The first `slip_on_loosen` times a giver loosens its grip, the taker's fingers
        # close fully: the taker does not hold the object (the giver still encloses it).
        self.slip_on_loosen = slip_on_loosen
        self.update_ratios = list(update_ratios)
        self.plans_per_call = list(plans_per_call)
        self.close_positions = list(gripper_close_positions)
        self.fail_on = fail_on
        self.calls = []
        self.model = 0
        self.saved_to = None
        self.hand_in_object = None     # what perception reports after each view (None: nothing)
        self.planned_from = []         # (current pose, history poses) of each plan_next_grasp
        self.planned_ids = []          # (current id, history ids) of each plan_next_grasp
        self.registers_after_handover = True   # False: every view after a commit is rejected
        self.committed = False
        self.unseen_per_call = []      # the selector's unseen estimate per plan_next_grasp (default: plans[0]'s)

    def _log(self, name, *args):
        self.calls.append((name, *args))
        if self.fail_on == name:
            raise PortError(f"{name}: node regrasp_sim gone")

    def reset_sim(self, obj, arm, seed):
        self._log("reset_sim", obj, arm)
        self.closed = {arm: -0.6}  # the sim closed this hand on the object
        return GraspSpec(arm=arm, pose=np.eye(4), width=0.06)

    def reset_model(self, arm):
        self._log("reset_model", arm)

    def plan_views(self, grasp):
        self._log("plan_views", grasp.arm)
        return [View(i, ["a"], [0.1 * i]) for i in range(3)]

    def move(self, names, positions, allow_contact=False):
        self._log("move", tuple(names), tuple(positions), allow_contact)
        return Motion(True)

    def capture_and_add(self, object_may_have_moved=False):
        self._log("capture_and_add (object may have moved)" if object_may_have_moved else "capture_and_add")
        if self.committed and not self.registers_after_handover:
            return ViewAdded(self.model, False, None)
        self.model += 100
        return ViewAdded(self.model, True, self.hand_in_object)

    def check_finish(self, threshold):
        self._log("check_finish")
        u = self.update_ratios.pop(0)
        return FinishCheck(u < threshold, u, 10, self.model)

    def plan_next_grasp(self, current, history, selector, seed):
        self._log("plan_next_grasp", current.arm, len(history))
        self.planned_from.append((np.array(current.pose), [np.array(h.pose) for h in history]))
        self.planned_ids.append((current.id, [h.id for h in history]))
        plans = self.plans_per_call.pop(0) if self.plans_per_call else []
        unseen = self.unseen_per_call.pop(0) if self.unseen_per_call else \
            (plans[0].predicted_unseen_fraction if plans else -1.0)
        return plans, "" if plans else "no candidate: every antipodal grasp overlaps the hand", unseen

    def gripper(self, arm, target):
        self._log("gripper", arm, target)
        if target < -0.9:  # the close command: a closed hand re-checked reads the same again
            if self.closed.get(arm) is None:
                self.closed[arm] = self.close_positions.pop(0)
                if self.knock_out_on_miss and self.closed[arm] < -0.95:
                    for other in self.closed:
                        if other != arm and self.closed[other] is not None:
                            self.closed[other] = -0.959931088597
            return GripperResult(True, self.closed[arm], True)
        if target < -0.05 and self.closed.get(arm) is not None:  # a holding hand loosens its grip
            if self.slip_on_loosen:
                self.slip_on_loosen -= 1
                for other, value in self.closed.items():
                    if other != arm and value is not None:
                        self.closed[other] = -0.959931088597
            elif self.settle_on_loosen:
                to = self.settle_on_loosen.pop(0)
                for other, value in self.closed.items():
                    if other != arm and value is not None:
                        self.closed[other] = to
            return GripperResult(True, target, False)
        was_holding = self.closed.get(arm) is not None
        self.closed[arm] = None
        if self.drop_on_release and was_holding:  # the other hand alone cannot hold it
            for other, value in self.closed.items():
                if value is not None:
                    self.closed[other] = -0.959931088597
        return GripperResult(True, target, False)

    def commit_grasp(self, new_arm):
        self._log("commit_grasp", new_arm)
        self.committed = True
        return self.model

    def save_model(self, out_dir):
        self._log("save_model", out_dir)
        self.saved_to = out_dir
        return out_dir + "/model.ply", out_dir + "/mesh.ply", self.model


JOINTS = ["arm_left_1_joint", "arm_right_1_joint", "head_1_joint"]


def plan(arm, k):
    # postures: approach = 1 + k, handover = 2 + k, retreat = 3 + k (every joint)
    return Handover(GraspSpec(arm=arm, pose=np.eye(4), id=k), JOINTS, [1.0 + k] * 3, [2.0 + k] * 3,
                    [3.0 + k] * 3, -0.4)


def states(session):
    return [t["to"] for t in session.stats.transitions]


def test_done_after_one_handover():
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1)]], [-0.6])
    s = ModelingSession(SessionConfig("mug", output_dir="/tmp/x"), ports, log=lambda m: None)
    stats = s.run()
    assert stats.state == State.DONE
    assert stats.regrasps == 1 and stats.grasp_failures == 0 and stats.views_captured == 6
    assert stats.active_arm == "right"
    # u < r: the planner is asked whether a reachable grasp would still add r; it has no
    # candidate (and no prediction), so the update ratio decides.
    assert states(s) == ["RESETTING", "OBSERVE", "CHECK_FINISH", "PLAN_NEXT_GRASP", "HANDOVER", "OBSERVE",
                         "CHECK_FINISH", "PLAN_NEXT_GRASP", "DONE"]
    assert stats.end_reason.startswith("update ratio 0.0100 < r = 0.1 and no grasp candidate left")
    # Handover order: receiving gripper opens, giver + head to the handover, taker approaches,
    # taker reaches, close, giver loosens (after reading its hold) and the taker is re-closed,
    # giver opens, commit, giver retreats, giver parks.
    names = [c[0] for c in ports.calls]
    i = names.index("plan_next_grasp")
    assert names[i + 1:i + 14] == ["gripper", "move", "move", "move", "gripper", "gripper", "gripper", "gripper",
                                   "gripper", "gripper", "commit_grasp", "move", "move"]
    assert ports.calls[i + 2][1:3] == (("arm_left_1_joint", "head_1_joint"), (3.0, 3.0))
    assert ports.calls[i + 3][1:3] == (("arm_right_1_joint",), (2.0,))
    assert ports.calls[i + 4][1:3] == (("arm_right_1_joint",), (3.0,))
    assert ports.calls[i + 5][1] == "right"                         # taker closes
    assert ports.calls[i + 6][1] == "left" and ports.calls[i + 6][2] < -0.9   # giver's hold read
    assert ports.calls[i + 7] == ("gripper", "left", pytest.approx(-0.6 + 0.05))   # giver loosens
    assert ports.calls[i + 8][1] == "right"                         # taker re-closed: still holds
    assert ports.calls[i + 9] == ("gripper", "left", 0.0)
    assert ports.calls[i + 10][1] == "right"  # the taker's hold is checked once the giver let go
    assert ports.calls[i + 12][1:] == (("arm_left_1_joint",), (4.0,), True)
    assert ports.calls[i + 13][1][0] == "arm_left_1_joint" and len(ports.calls[i + 13][1]) == 7
    assert ports.saved_to == "/tmp/x"
    assert [g["arm"] for g in stats.grasp_sequence] == ["left", "right"]


def test_first_grasp_never_finishes_even_with_low_ratio():
    # u is meaningless before any handover (P is empty): the loop must re-grasp.
    ports = ScriptedPorts([0.0, 0.0], [[plan("right", 1)]], [-0.6])
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 1


def test_grasp_failure_tries_the_next_alternative():
    # First candidate: fingers close fully (on nothing) -> failure; second holds.
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)]], [-0.95, -0.6])
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE
    assert stats.grasp_failures == 1 and stats.regrasps == 1
    assert stats.grasp_sequence[-1]["id"] == 2
    # After the failure the taker opened and backed off to the approach posture.
    taker = [(c[2][0], c[3]) for c in ports.calls if c[0] == "move" and c[1] == ("arm_right_1_joint",)]
    # candidate 1: approach 2, grasp 3, back off to 2 (contact allowed); candidate 2: 3, 4
    assert taker == [(2.0, False), (3.0, False), (2.0, True), (3.0, False), (4.0, False)]
    parks = [c for c in ports.calls if c[0] == "move" and len(c[1]) == 7]
    assert [c[1][0] for c in parks] == ["arm_right_1_joint", "arm_left_1_joint"]  # failed taker, then giver
    # Closing on nothing did not touch the object: no re-locating tour.
    assert ("capture_and_add (object may have moved)",) not in ports.calls


def test_every_alternative_failing_gives_up():
    ports = ScriptedPorts([1.0], [[plan("right", 1), plan("right", 2)]], [-0.95, -0.959931088597])
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()
    assert stats.state == State.GAVE_UP and stats.grasp_failures == 2
    assert "failed" in stats.detail and "planning again found none" in stats.detail
    # planned once, then again (replans = 2) until the planner had nothing left
    assert [c[0] for c in ports.calls].count("plan_next_grasp") == 2


def test_every_candidate_failing_plans_again_and_the_new_plan_succeeds():
    closed = -0.959931088597
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1)], [plan("right", 2)], [plan("right", 3)]],
                          [closed, closed, -0.6])
    stats = ModelingSession(SessionConfig("mug", finish_rule="update_ratio"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 1 and stats.grasp_failures == 2
    seeds = [c for c in ports.calls if c[0] == "plan_next_grasp"]
    assert len(seeds) == 3
    assert stats.grasp_sequence[-1]["id"] == 3
    assert sum("planning again" in t["detail"] for t in stats.transitions) == 2


def test_replanning_is_bounded():
    closed = -0.959931088597
    ports = ScriptedPorts([1.0], [[plan("right", k)] for k in range(1, 6)], [closed] * 5)
    stats = ModelingSession(SessionConfig("mug", replans=1), ports, log=lambda m: None).run()
    assert stats.state == State.GAVE_UP and "in 2 plans" in stats.detail and stats.grasp_failures == 2


def test_no_candidate_gives_up_with_reason():
    ports = ScriptedPorts([1.0], [[]], [])
    stats = ModelingSession(SessionConfig("mug", output_dir="/tmp/y"), ports, log=lambda m: None).run()
    assert stats.state == State.GAVE_UP
    assert "no grasp candidate" in stats.detail and "overlaps the hand" in stats.detail
    assert ports.saved_to == "/tmp/y"


def test_cancel_aborts_and_saves_partial_model():
    ports = ScriptedPorts([1.0, 1.0], [[plan("right", 1)]], [-0.6])
    session = ModelingSession(SessionConfig("mug", output_dir="/tmp/z"), ports, log=lambda m: None)
    orig = ports.capture_and_add

    def capture_then_cancel(**kw):
        session.cancel()
        return orig(**kw)
    ports.capture_and_add = capture_then_cancel
    stats = session.run()
    assert stats.state == State.ABORTED and "cancel" in stats.detail
    assert stats.views_captured == 1
    assert ports.saved_to == "/tmp/z"


@pytest.mark.parametrize("where", ["plan_views", "capture_and_add", "commit_grasp"])
def test_a_dead_peer_aborts_with_the_reason(where):
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1)]], [-0.6], fail_on=where)
    stats = ModelingSession(SessionConfig("mug", output_dir="/tmp/w"), ports, log=lambda m: None).run()
    assert stats.state == State.ABORTED
    assert "regrasp_sim gone" in stats.detail
    assert ports.saved_to == "/tmp/w"


def test_regrasp_limit_gives_up():
    ports = ScriptedPorts([1.0, 1.0], [[plan("right", 1)]], [-0.6])
    stats = ModelingSession(SessionConfig("mug", max_regrasps=1), ports, log=lambda m: None).run()
    assert stats.state == State.GAVE_UP and "limit" in stats.detail


def test_closing_far_past_the_grasp_width_is_a_failure():
    # Expected position -0.4 rad for the grasp width; the fingers end at -0.75: they caught
    # at most an edge. The next candidate closes at -0.45 and holds.
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)]], [-0.75, -0.45])
    stats = ModelingSession(SessionConfig("mug", relocalize_after_disturbance=False), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.grasp_failures == 1 and stats.regrasps == 1
    # Both closings are recorded against the planned position, the failed one with its reason.
    assert [(c["arm"], c["expected"], c["closed"]) for c in stats.closings] == [("right", -0.4, -0.75),
                                                                               ("right", -0.4, -0.45)]
    assert "closed past the grasp width" in stats.closings[0]["failure"] and stats.closings[1]["failure"] == ""


def test_object_slipping_out_after_the_giver_opens_aborts_with_the_reason():
    # The taker's fingers first stop on the object (-0.6) but close fully (-0.96) once the
    # giver has let go: the object fell.
    ports = ScriptedPorts([1.0], [[plan("right", 1)]], [-0.6], drop_on_release=True)
    stats = ModelingSession(SessionConfig("mug", output_dir="/tmp/v"), ports, log=lambda m: None).run()
    assert stats.state == State.ABORTED and "slipped out of the right hand" in stats.detail
    assert stats.regrasps == 0 and ports.saved_to == "/tmp/v"


def test_an_object_knocked_out_of_the_givers_hand_by_a_miss_aborts_as_lost():
    """Regression (bowl, benchmark): the taker closed on nothing and the bowl fell from the
    giver's hand; the session went on to plan from a hand holding nothing and ended
    GAVE_UP with the planner's complaint. The giver's hold is checked after a failed attempt."""
    ports = ScriptedPorts([1.0], [[plan("right", 1), plan("right", 2)]], [-0.959931088597, -0.6],
                          knock_out_on_miss=True)
    stats = ModelingSession(SessionConfig("mug", output_dir="/tmp/k"), ports, log=lambda m: None).run()
    assert stats.state == State.ABORTED and stats.grasp_failures == 1, stats.detail
    assert "slipped out of the left hand after a failed handover attempt (candidate 1)" in stats.detail
    assert [c[0] for c in ports.calls].count("plan_next_grasp") == 1 and ports.saved_to == "/tmp/k"
    # Still held: the next candidate is tried (test_grasp_failure_tries_the_next_alternative).


def test_taker_not_holding_when_the_giver_loosens_is_a_grasp_failure_and_the_giver_takes_it_back():
    # Candidate 1: the taker's fingers stop on something (-0.6) but close fully once the
    # giver loosens its grip: they did not hold the object. The giver closes again (it still
    # has the object), the taker backs off, and candidate 2 holds.
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)]], [-0.6, -0.6], slip_on_loosen=1)
    stats = ModelingSession(SessionConfig("mug", relocalize_after_disturbance=False), ports, log=lambda m: None).run()
    assert stats.state == State.DONE
    assert stats.grasp_failures == 1 and stats.regrasps == 1
    assert stats.grasp_sequence[-1]["id"] == 2
    left = [c[2] for c in ports.calls if c[0] == "gripper" and c[1] == "left"]
    loosen = left.index(pytest.approx(-0.55))
    # after loosening, the giver closes again before it ever opens fully
    assert left[loosen + 1] < -0.9 and 0.0 in left[loosen + 1:]
    assert left.index(0.0) > loosen + 1
    # the failed taker opened and backed off to its approach posture (contact allowed)
    taker = [(c[2][0], c[3]) for c in ports.calls if c[0] == "move" and c[1] == ("arm_right_1_joint",)]
    assert taker[:3] == [(2.0, False), (3.0, False), (2.0, True)]


class WeighingPorts(ScriptedPorts):
    """ScriptedPorts whose wrists are weighed: each call returns the next of `loads`
    ({arm: kg}), or raises PortError for an entry that is an exception."""

    def __init__(self, *a, loads=(), **k):
        super().__init__(*a, **k)
        self.loads = list(loads)

    def wrist_loads(self):
        self._log("wrist_loads")
        out = self.loads.pop(0)
        if isinstance(out, Exception):
            raise out
        return out


def test_no_next_grasp_with_little_left_unseen_is_done():
    # After one handover the planner finds no next grasp; the grasp's own update ratio is
    # high (0.3 >= r), but the last plan predicted only 2 % of the surface unseen: done.
    import dataclasses
    first = dataclasses.replace(plan("right", 1), predicted_update_ratio=0.5, predicted_unseen_fraction=0.02)
    ports = ScriptedPorts([1.0, 0.3], [[first]], [-0.6])
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 1, stats.detail
    assert "less than r = 0.1 of the surface is left unseen" in stats.detail
    # The paper's rule (Algorithm 3) does not look at the prediction: no candidate, u >= r.
    ports = ScriptedPorts([1.0, 0.3], [[first]], [-0.6])
    stats = ModelingSession(SessionConfig("mug", finish_rule="update_ratio"), ports, log=lambda m: None).run()
    assert stats.state == State.GAVE_UP, stats.detail


def test_no_handover_after_the_last_tour_is_done_by_that_plans_estimate():
    # The first plan (before its tour) predicted 15 % unseen; after the tour the planner found
    # no handover with collision-free motions, but its selector saw only 1 % left: DONE on
    # that estimate, not on the stale one from before the tour (which says GAVE_UP).
    import dataclasses
    first = dataclasses.replace(plan("right", 1), predicted_update_ratio=0.5, predicted_unseen_fraction=0.15)
    ports = ScriptedPorts([1.0, 0.3], [[first], []], [-0.6])
    ports.unseen_per_call = [0.15, 0.01]
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 1, stats.detail
    assert "predicted 0.0100" in stats.detail and stats.predicted_unseen_fraction == 0.01
    ports = ScriptedPorts([1.0, 0.3], [[first], []], [-0.6])
    ports.unseen_per_call = [0.15, -1.0]          # no estimate from the failed call: the last one stands
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()
    assert stats.state == State.GAVE_UP, stats.detail


def test_a_taker_whose_wrist_does_not_carry_the_weight_gives_it_back_to_the_giver():
    # Candidate 1: the taker's fingers stay put when the giver loosens, but its wrist carries
    # 10 % of the object's weight: it does not hold it, the giver takes it back. Candidate 2's
    # taker carries 90 %: the giver lets go.
    logs = []
    ports = WeighingPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)]], [-0.6, -0.6],
                          loads=[{"left": 0.27, "right": 0.03}, {"left": 0.03, "right": 0.27}])
    stats = ModelingSession(SessionConfig("mug", relocalize_after_disturbance=False, release_load_share=0.5), ports,
                            log=logs.append).run()
    assert stats.state == State.DONE and stats.regrasps == 1 and stats.grasp_failures == 1
    assert stats.grasp_sequence[-1]["id"] == 2
    assert "the right wrist carries 10% of the object's 300 g" in stats.failures[0]["why"], stats.failures
    left = [c[2] for c in ports.calls if c[0] == "gripper" and c[1] == "left"]
    loosen = left.index(pytest.approx(-0.55))
    assert left[loosen + 1] < -0.9                       # taken back before anything opens
    assert any("the right wrist carries 90%" in m for m in logs), logs


@pytest.mark.parametrize("reading", [{"left": 0.01, "right": 0.005},          # too light to tell
                                     PortError("no /wrist_ft readings")])     # no sensor
def test_without_a_weight_to_read_the_fingers_decide(reading):
    logs = []
    ports = WeighingPorts([1.0, 0.01], [[plan("right", 1)]], [-0.6], loads=[reading])
    stats = ModelingSession(SessionConfig("mug", release_load_share=0.5), ports, log=logs.append).run()
    assert stats.state == State.DONE and stats.grasp_failures == 0 and stats.regrasps == 1
    assert ("the fingers decide" in " ".join(logs)) == isinstance(reading, Exception)


@pytest.mark.parametrize("settles, reprobe, held", [((-0.75, -0.75), True, True),     # settled, then held
                                                    ((-0.75, -0.85), True, False),    # kept sliding
                                                    ((-0.75,), False, False)])        # no second probe
def test_a_taker_that_settles_onto_the_object_is_probed_once_more(settles, reprobe, held):
    # Regression (bowl, benchmark): the taker's fingers closed 0.11 rad further when the
    # giver loosened, still on the object; taken back at once, the bowl fell from the giver.
    # Probed again with the giver loosened twice as far, fingers that stay hold it: the
    # handover goes on. Fingers that keep closing did not: the giver takes it back.
    logs = []
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)]], [-0.6, -0.6],
                          settle_on_loosen=settles)
    stats = ModelingSession(SessionConfig("mug", relocalize_after_disturbance=False, release_reprobe=reprobe),
                            ports, log=logs.append).run()
    assert stats.state == State.DONE and stats.regrasps == 1
    left = [c[2] for c in ports.calls if c[0] == "gripper" and c[1] == "left"]
    if held:
        assert stats.grasp_failures == 0 and stats.grasp_sequence[-1]["id"] == 1
        loosen = left.index(pytest.approx(-0.55))
        assert left[loosen + 1:loosen + 3] == [pytest.approx(-0.5), 0.0]     # looser, then let go
        assert any("settled from -0.600 to -0.750 rad" in m for m in logs), logs
    else:
        assert stats.grasp_failures == 1 and stats.grasp_sequence[-1]["id"] == 2
        assert (pytest.approx(-0.5) in left) == reprobe       # the second, looser probe
        assert not any("settled" in m for m in logs)


def test_release_probe_off_opens_at_once():
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1)]], [-0.6])
    stats = ModelingSession(SessionConfig("mug", release_probe=0.0), ports, log=lambda m: None).run()
    assert stats.state == State.DONE
    assert not any(c[0] == "gripper" and -0.9 < c[2] < -0.05 for c in ports.calls)


def test_fingers_blocked_before_the_grasp_width_is_a_failure():
    # Expected -0.4 rad; the fingers stop at -0.2 (about 28 mm wider than the grasp): they were
    # blocked before reaching the object where it was planned. The next candidate holds.
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)]], [-0.2, -0.45])
    stats = ModelingSession(SessionConfig("mug", relocalize_after_disturbance=False), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.grasp_failures == 1 and stats.regrasps == 1
    assert "blocked" in " ".join(t["detail"] for t in stats.transitions) or stats.grasp_sequence[-1]["id"] == 2


@pytest.mark.parametrize("failure", ["blocked before the grasp width", "not held when the giver loosens"])
def test_a_pushed_object_is_relocated_before_planning_again(failure):
    # Candidate 1 touched the object and failed: its fingers stopped far before the grasp
    # width, or the taker did not hold it when the giver loosened (the giver took it back).
    # Candidate 2 of that plan (planned for where the object was) is not tried: the left
    # hand tours its views again, its first view lets registration correct a moved object,
    # and the next plan starts from the hand pose perception reports.
    moved = np.eye(4)
    moved[:3, 3] = [0.01, -0.02, 0.0]
    closings = [-0.2, -0.4] if failure.startswith("blocked") else [-0.6, -0.4]
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)], [plan("right", 3)]], closings,
                          slip_on_loosen=0 if failure.startswith("blocked") else 1)
    ports.hand_in_object = moved
    s = ModelingSession(SessionConfig("mug", finish_rule="update_ratio"), ports, log=lambda m: None)
    stats = s.run()
    assert stats.state == State.DONE and stats.grasp_failures == 1 and stats.regrasps == 1
    assert stats.grasp_sequence[-1]["id"] == 3
    names = [c[0] for c in ports.calls]
    assert names.count("capture_and_add (object may have moved)") == 1
    first_moved = names.index("capture_and_add (object may have moved)")
    assert names.index("plan_next_grasp", first_moved) > first_moved      # re-located, then planned
    assert names.count("plan_views") == 3                                 # first tour, re-locating tour, after
    (pose0, _), (pose1, hist1) = ports.planned_from
    np.testing.assert_allclose(pose0, np.eye(4))
    np.testing.assert_allclose(pose1, moved)
    np.testing.assert_allclose(hist1[-1], moved)      # the history's current grasp moved with it
    assert sum("re-locating the object" in t["detail"] for t in stats.transitions) == 1


def test_a_relocated_planner_grasp_goes_back_with_id_0():
    # After a first handover the right hand holds planner grasp 5; the next plan's first
    # candidate is blocked (pushed the object): re-located, grasp 5's pose is no longer the
    # one the planner issued, so it goes back as id 0 (the planner refuses a known id with
    # another pose).
    moved = np.eye(4)
    moved[:3, 3] = [0.0, 0.01, 0.005]
    ports = ScriptedPorts([1.0, 0.5, 0.01], [[plan("right", 5)], [plan("left", 6), plan("left", 7)], [plan("left", 8)]],
                          [-0.4, -0.2, -0.4])
    ports.hand_in_object = moved
    stats = ModelingSession(SessionConfig("mug", finish_rule="update_ratio"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 2 and stats.grasp_failures == 1
    assert ports.planned_ids == [(0, [0]), (5, [0, 5]), (0, [0, 0])]
    np.testing.assert_allclose(ports.planned_from[2][0], moved)
    assert [g["id"] for g in stats.grasp_sequence] == [0, 5, 8]


def test_relocating_keeps_the_pose_when_no_view_registers():
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1)], [plan("right", 2)]], [-0.2, -0.4])
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()   # reports no pose
    assert stats.state == State.DONE
    # every view of the re-locating tour asked for a moved object (none was registered)
    assert [c[0] for c in ports.calls].count("capture_and_add (object may have moved)") == 3
    np.testing.assert_allclose(ports.planned_from[1][0], np.eye(4))


def test_a_tour_with_no_view_registered_after_a_handover_does_not_finish():
    """The object pivoted in the taking hand: nothing merged means u = 0, which must not
    read as "nothing new to see"."""
    ports = ScriptedPorts([1.0, 0.0], [[plan("right", 1)]], [-0.6])
    ports.registers_after_handover = False
    s = ModelingSession(SessionConfig("mug", output_dir="/tmp/x"), ports, log=lambda m: None)
    stats = s.run()
    assert stats.state == State.ABORTED and stats.regrasps == 1
    assert "moved in the right hand at the handover" in stats.detail and "none of its 3 views" in stats.detail
    assert ports.saved_to == "/tmp/x"           # the earlier grasps' model is kept
    # one view registered is enough to trust the ratio
    ports = ScriptedPorts([1.0, 0.0], [[plan("right", 1)]], [-0.6])
    assert ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run().state == State.DONE


def predicted_plan(arm, k, u):
    p = plan(arm, k)
    p.predicted_update_ratio = u
    return p


def test_a_prediction_below_r_finishes_without_the_confirming_regrasp():
    # After the first handover u = 0.3 (not finished); the selector predicts no candidate
    # would add more than 4 %: done, no second handover.
    ports = ScriptedPorts([1.0, 0.3], [[predicted_plan("right", 1, 0.6)],
                                       [predicted_plan("left", 2, 0.04), predicted_plan("left", 3, 0.02)]], [-0.6])
    s = ModelingSession(SessionConfig("mug", output_dir="/tmp/x"), ports, log=lambda m: None)
    stats = s.run()
    assert stats.state == State.DONE and stats.regrasps == 1
    assert "no reachable grasp would add" in stats.end_reason and "0.0400" in stats.end_reason
    assert stats.end_reason == stats.transitions[-1]["detail"]
    assert [c[0] for c in ports.calls].count("commit_grasp") == 1


def test_a_low_update_ratio_does_not_finish_while_a_reachable_grasp_would_add_r():
    """The failure this rule fixes: after a re-grasp whose views mostly repeated earlier
    ones, u = 0.063 < r = 0.1, yet a candidate's views would see 15 % of the surface for the
    first time. Not done: the session hands over to it, and finishes once the best
    candidate predicts less than r."""
    ports = ScriptedPorts([1.0, 0.063, 0.12],
                          [[predicted_plan("right", 1, 0.5)],
                           [predicted_plan("left", 2, 0.15), predicted_plan("left", 3, 0.05)],
                           [predicted_plan("right", 4, 0.03)]], [-0.6, -0.6])
    for p in ports.plans_per_call[1]:
        p.predicted_unseen_fraction = 0.16
    ports.plans_per_call[2][0].predicted_unseen_fraction = 0.02
    s = ModelingSession(SessionConfig("mug", output_dir="/tmp/x"), ports, log=lambda m: None)
    stats = s.run()
    assert stats.state == State.DONE and stats.regrasps == 2
    assert [g["id"] for g in stats.grasp_sequence] == [0, 1, 2]
    assert "no reachable grasp would add >= r = 0.1: the best predicts 0.0300" in stats.end_reason
    assert stats.predicted_unseen_fraction == pytest.approx(0.02)
    # the paper's rule on the same measurements stops at u = 0.063 (Algorithm 3)
    ports = ScriptedPorts([1.0, 0.063], [[plan("right", 1)]], [-0.6])
    stats = ModelingSession(SessionConfig("mug", selector="paper"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 1
    assert "update ratio 0.0630 < r = 0.1 (Algorithm 3)" in stats.end_reason


def test_the_paper_selector_finishes_by_algorithm_3_without_planning():
    # u < r after a re-grasp: done before any plan is asked for (the paper's loop, Table I)
    ports = ScriptedPorts([1.0, 0.2, 0.05], [[plan("right", 1)], [plan("left", 2)]], [-0.6, -0.6])
    stats = ModelingSession(SessionConfig("mug", selector="paper"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 2
    assert [c[0] for c in ports.calls].count("plan_next_grasp") == 2
    assert stats.predicted_unseen_fraction == -1.0


@pytest.mark.parametrize("case", ["no candidate", "every handover fails"])
def test_a_low_update_ratio_finishes_when_the_predicted_regrasp_cannot_happen(case):
    closed = -0.959931088597
    second = [] if case == "no candidate" else [predicted_plan("left", 2, 0.2)]
    ports = ScriptedPorts([1.0, 0.05], [[predicted_plan("right", 1, 0.5)], second], [-0.6, closed])
    stats = ModelingSession(SessionConfig("mug", replans=0), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 1
    assert stats.end_reason.startswith("update ratio 0.0500 < r = 0.1 and ")
    # with u >= r the same is a give-up
    ports = ScriptedPorts([1.0, 0.3], [[predicted_plan("right", 1, 0.5)], list(second)], [-0.6, closed])
    assert ModelingSession(SessionConfig("mug", replans=0), ports, log=lambda m: None).run().state == State.GAVE_UP


def test_a_new_plan_after_every_candidate_failed_is_held_to_the_same_rule():
    # the grasp predicted to add 20 % cannot be handed over; planning again, the best left
    # predicts 3 %: done (u = 0.3 says nothing of what the next grasp would add)
    closed = -0.959931088597
    ports = ScriptedPorts([1.0, 0.3], [[predicted_plan("right", 1, 0.5)], [predicted_plan("left", 2, 0.2)],
                                       [predicted_plan("left", 3, 0.03)]], [-0.6, closed])
    stats = ModelingSession(SessionConfig("mug", replans=1), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.regrasps == 1 and stats.grasp_failures == 1
    assert "the best predicts 0.0300" in stats.end_reason


@pytest.mark.parametrize("case", ["first grasp", "one candidate above r", "no prediction", "update ratio rule"])
def test_a_prediction_never_finishes_when_it_should_not(case):
    second = {"one candidate above r": [predicted_plan("left", 2, 0.04), predicted_plan("left", 3, 0.2)],
              "no prediction": [predicted_plan("left", 2, 0.04), predicted_plan("left", 3, -1.0)]}
    if case == "first grasp":   # before any re-grasp the hidden part behind the first hand is unknown
        ports = ScriptedPorts([1.0, 0.01], [[predicted_plan("right", 1, 0.0)]], [-0.6])
    else:
        ports = ScriptedPorts([1.0, 0.3, 0.01], [[predicted_plan("right", 1, 0.6)],
                                                 second.get(case, [predicted_plan("left", 2, 0.01)])],
                              [-0.6, -0.6])
    cfg = SessionConfig("mug", output_dir="/tmp/x",
                        finish_rule="update_ratio" if case == "update ratio rule" else "auto")
    stats = ModelingSession(cfg, ports, log=lambda m: None).run()
    assert stats.state == State.DONE
    assert stats.regrasps == (1 if case == "first grasp" else 2)
    assert "update ratio" in stats.transitions[-1]["detail"]


def test_the_report_trace_and_the_observer_pictures_of_every_grasp(tmp_path):
    """Pictures at the start and after each handover (written beside the model, named in
    the grasp sequence); every view, finish check, grasp failure and port call recorded; a
    picture the sim cannot take costs that picture, not the session."""
    ports = ScriptedPorts([1.0, 0.01], [[plan("right", 1), plan("right", 2)]], [-0.96, -0.6])
    shots = iter([np.full((6, 8, 3), 10, np.uint8), PortError("observer picture: sim busy")])

    def render_observer():
        shot = next(shots)
        if isinstance(shot, Exception):
            raise shot
        return shot
    ports.render_observer = render_observer
    logged = []
    s = ModelingSession(SessionConfig("mug", output_dir=str(tmp_path)), ports, log=logged.append)
    stats = s.run()
    assert stats.state == State.DONE and stats.grasp_failures == 1
    assert stats.grasp_sequence[0]["picture"] == "grasps/grasp_0.png" and (tmp_path / "grasps" / "grasp_0.png").is_file()
    assert "picture" not in stats.grasp_sequence[1] and any("no observer picture of grasp 1" in m for m in logged)
    assert [v["grasp"] for v in stats.views] == [0, 0, 0, 1, 1, 1]
    assert [v["points_in_model"] for v in stats.views] == [100, 200, 300, 400, 500, 600]
    assert [(c["grasp"], c["views"]) for c in stats.finish_checks] == [(0, 3), (1, 6)]
    assert len(stats.failures) == 1 and stats.failures[0]["arm"] == "right" and "nothing" in stats.failures[0]["why"]
    # Every port call, in order, with its activity and a non-negative interval.
    names = [c[0] for c in ports.calls]
    assert [c[1] for c in stats.port_calls if c[1] != "render_observer"] == names
    assert {c[0] for c in stats.port_calls} == {"planning", "motion", "perception", "report"}
    assert all(0.0 <= c[2] <= c[3] for c in stats.port_calls)


def test_the_release_is_not_weighed_by_default():
    ports = WeighingPorts([1.0, 0.01], [[plan("right", 1)]], [-0.6], loads=[{"left": 0.3, "right": 0.0}])
    stats = ModelingSession(SessionConfig("mug"), ports, log=lambda m: None).run()
    assert stats.state == State.DONE and stats.grasp_failures == 0
    assert not any(c[0] == "wrist_loads" for c in ports.calls)
