"""The overhead benchmark compares only the pairs of sessions that did the same work."""
from regrasp_viewer.benchmarks.viewer_overhead import summarize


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
