"""The overhead benchmark compares only the pairs of sessions that did the same work, or holds
the work fixed by costing the same port calls at the durations with and without the viewer."""
import pytest

from regrasp_viewer.benchmarks.viewer_overhead import same_work_overhead, summarize


def _run(viewer, wall, status="DONE", views=19, regrasps=1):
    return {"viewer": viewer, "rc": 0, "status": status, "wall_time_s": wall, "views": views, "regrasps": regrasps}


def test_pairs_that_did_other_work_are_left_out():
    runs = [_run(False, 100.0), _run(True, 103.0),
            _run(False, 120.0), _run(True, 60.0, status="GAVE_UP", views=8, regrasps=0),   # ended earlier
            _run(False, 110.0, "GAVE_UP", 8, 0), _run(True, 115.5, "GAVE_UP", 8, 0)]
    r = summarize("mug", 0, runs)
    assert r["pairs_compared"] == 2
    assert r["median_wall_off_s"] == 105.0 and r["median_wall_on_s"] == 109.25
    assert abs(r["overhead"] - (109.25 / 105.0 - 1.0)) < 1e-12
    assert "overhead" not in summarize("mug", 0, runs[2:4])


def _calls(plan_s, views, view_s, wall_extra=2.0):
    """A session's port calls: `views` captures of view_s each, two plans of plan_s."""
    calls, t = [], 0.0
    for d, name in [(plan_s, "plan_next_grasp"), (plan_s, "plan_next_grasp")] + [(view_s, "capture_and_add")] * views:
        calls.append(["x", name, t, t + d])
        t += d
    return calls, t + wall_extra


def test_the_same_work_is_costed_at_both_durations():
    """Sessions with the viewer took 10 % longer per call and did fewer views: the estimate
    costs the sessions without the viewer's calls (2 plans, 20 views) at both durations, so the
    work the others skipped does not count as speed."""
    off, on = [], []
    for views, plan_s, view_s, viewer, lst in [(20, 10.0, 1.0, False, off), (20, 10.0, 1.0, False, off),
                                                (12, 11.0, 1.1, True, on), (14, 11.0, 1.1, True, on)]:
        calls, wall = _calls(plan_s, views, view_s)
        lst.append({"viewer": viewer, "wall_time_s": wall, "port_calls": calls, "status": "DONE",
                    "views": views, "regrasps": 1})
    r = same_work_overhead(off, on)
    assert r["wall_off_s"] == pytest.approx(2 + 2 * 10 + 20 * 1.0)
    assert r["wall_on_s"] == pytest.approx(2 + 2 * 11 + 20 * 1.1)
    assert r["overhead"] == pytest.approx(46.0 / 42.0 - 1.0)
    # The raw medians would have called the viewer faster (fewer views).
    assert statistics_median([x["wall_time_s"] for x in on]) < statistics_median([x["wall_time_s"] for x in off])
    assert "same_work" in summarize("mug", 0, [off[0], on[0], off[1], on[1]])
    # A port the sessions without the viewer used but the others never did: no estimate.
    assert same_work_overhead(off, [{"viewer": True, "wall_time_s": 5.0, "port_calls": [["x", "other", 0, 1]]}]) is None


def statistics_median(xs):
    import statistics
    return statistics.median(xs)
