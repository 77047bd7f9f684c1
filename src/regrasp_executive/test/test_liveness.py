"""The watchdog's rule: absent from the graph past a timeout is dead; present but silent is slow."""
from regrasp_executive.core.liveness import PeerWatch

PEERS = ["regrasp_sim", "regrasp_perception", "regrasp_planner"]


def watch():
    return PeerWatch(PEERS, missing_timeout=3.0, topics={"/joint_states": ("regrasp_sim", 5.0)})


def test_a_silent_peer_still_in_the_graph_is_slow_not_dead():
    w = watch()
    # The sim resets a hard object: no /joint_states for 30 s, but it stays in the graph.
    for t in range(0, 31):
        v = w.check(100.0 + t, PEERS, {"/joint_states": 100.0})
        assert v.dead == []
    assert v.slow == ["regrasp_sim (/joint_states silent for 30 s)"]
    assert w.check(131.0, PEERS, {"/joint_states": 130.5}).slow == []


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
    assert v.dead == ["regrasp_sim (absent from the ROS graph for 4 s)"] and v.slow == []
