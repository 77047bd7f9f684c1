"""The in-process session (no ROS): the state machine on the real sim, perception and
planner cores, with injected grasp failures detected and the model checked against the
true mesh."""
import json
import sys
from pathlib import Path

import pytest

from regrasp_executive.tools import in_process


@pytest.fixture(scope="module")
def box_session(tmp_path_factory):
    # Failure seed 1 at 60 %: the first new grasp of the session fails (the draws are
    # 0.51, 0.95, 0.14, ...), so detection and retrying are exercised on every run.
    out = tmp_path_factory.mktemp("in_process")
    r = in_process.run("box", seed=1, selector="paper", grasp_failure_rate=0.6, grasp_failure_seed=1,
                       out_dir=str(out), log=lambda m: None)
    return r, out


def test_box_with_injected_grasp_failures_is_modeled(box_session):
    r, tmp_path = box_session
    assert r["status"] == "DONE", r["detail"]
    assert r["regrasps"] >= 1
    assert r["injected_grasp_failures"] >= 1
    assert r["grasp_failures"] >= r["injected_grasp_failures"]     # every injected failure was seen
    assert r["coverage"] > 0.95 and r["f_score_5mm"] > 0.9
    saved = json.loads((tmp_path / "in_process.json").read_text())
    assert saved["status"] == "DONE" and (tmp_path / "model.ply").is_file()


def test_its_report_opened_in_chromium_shows_every_picture(box_session, tmp_path):
    """The session's report.html in headless Chromium: the model from six directions, the
    heat map and its scale, the mesh, the sim's picture of every grasp and the plots, each
    checked on the screenshot (kept under tmp_path); the grasp failure marked on the timeline."""
    sys.path.insert(0, str(Path(__file__).parent))
    import report_browser
    r, out = box_session
    html = out / "report.html"
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["grasp_sequence"]) == r["regrasps"] + 1
    names = [f"{kind}_{d}" for kind in ("model", "heat", "mesh") for d in ("+x", "-x", "+y", "-y", "+z", "-z")]
    names += ["heat_scale", "plot_views", "plot_coverage", "plot_timeline"]
    names += [f"grasp_{k}" for k in range(len(summary["grasp_sequence"]))]   # the start and each handover
    shot = report_browser.screenshot(html, tmp_path / "report.png")
    report_browser.check_pictures(html, shot, names)
    x, y, w, h = report_browser.layout_of(html)["plot_timeline"]
    timeline = shot[y:y + h, x:x + w].astype(int)
    failure_red = (timeline[..., 0] > 230) & (timeline[..., 1] < 40) & (timeline[..., 2] < 40)
    assert r["grasp_failures"] >= 1 and failure_red.sum() > 100 * r["grasp_failures"]
    for g in summary["grasp_sequence"]:
        assert f"{g['arm']} hand, width {1000 * g['width']:.0f} mm" in html.read_text()


def test_a_bad_object_is_a_clear_error(capsys):
    assert in_process.main(["no_such_object"]) == 1
    assert "unknown object 'no_such_object'" in capsys.readouterr().out
    r = in_process.run("no_such_object", log=lambda m: None)
    assert r["status"] == "ABORTED" and r["detail"].startswith("fault: reset: unknown object 'no_such_object'")
