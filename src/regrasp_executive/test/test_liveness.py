"""The watchdog's rule: absent from the graph past a timeout, or silent and deaf to a ping,
is dead; present, silent but answering, is slow."""
from regrasp_executive.core.liveness import PeerWatch

PEERS = ["regrasp_sim", "regrasp_perception", "regrasp_planner"]


def watch():
    return PeerWatch(PEERS, missing_timeout=3.0, ping_timeout=2.0, topics={"/joint_states": ("regrasp_sim", 5.0)})


def test_a_silent_peer_that_answers_is_slow_not_dead():
    """The sim resets a hard object for 30 s: no /joint_states, but it stays in the graph
    and answers every ping (each answered ping is cleared, the next tick pings again)."""
    w = watch()
    for t in range(0, 31):
        v = w.check(100.0 + t, PEERS, {"/joint_states": 100.0}, pinged={})
        assert v.dead == []
        assert v.ping == (["regrasp_sim"] if t > 5 else [])
    assert v.slow == ["regrasp_sim (/joint_states silent for 30 s)"]
    # A ping under way, not yet past its timeout: still slow.
    v = w.check(131.0, PEERS, {"/joint_states": 100.0}, pinged={"regrasp_sim": 130.0})
    assert v.dead == [] and v.ping == [] and v.slow
    assert w.check(132.0, PEERS, {"/joint_states": 131.5}).slow == []


def test_a_silent_peer_that_does_not_answer_is_dead():
    """Killed: the graph still lists it until its lease runs out, but it answers nothing."""
    w = watch()
    v = w.check(10.0, PEERS, {"/joint_states": 4.0}, pinged={"regrasp_sim": 7.5})
    assert v.dead == ["regrasp_sim (/joint_states silent for 6 s, no answer to a ping for 2 s)"]


def test_a_peer_absent_from_the_graph_past_the_timeout_is_dead():
    w = watch()
    present = ["regrasp_sim", "regrasp_planner"]
    assert w.check(10.0, present, {}).dead == []
    assert w.check(12.9, present, {}).dead == []          # discovery may blink
    assert w.check(13.5, present, {}).dead == ["regrasp_perception (absent from the ROS graph for 4 s)"]


def test_a_peer_that_comes_back_starts_its_timeout_anew():
    w = watch()
    w.check(0.0, ["regrasp_sim"], {})
    w.check(2.5, PEERS, {})                                # back before the timeout
    assert w.check(5.0, ["regrasp_sim"], {}).dead == []   # missing again since 5.0, not since 0.0
    assert len(w.check(8.5, ["regrasp_sim"], {}).dead) == 2


def test_silence_of_an_absent_sim_is_not_counted_twice():
    w = watch()
    w.check(0.0, PEERS[1:], {"/joint_states": -10.0})
    v = w.check(4.0, PEERS[1:], {"/joint_states": -10.0})
    assert v.dead == ["regrasp_sim (absent from the ROS graph for 4 s)"] and v.slow == [] and v.ping == []
