"""The in-process session (no ROS): the state machine on the real sim, perception and
planner cores, with injected grasp failures detected and the model checked against the
true mesh."""
import json

from regrasp_executive.tools import in_process


def test_box_with_injected_grasp_failures_is_modeled(tmp_path):
    # Failure seed 1 at 60 %: the first new grasp of the session fails (the draws are
    # 0.51, 0.95, 0.14, ...), so detection and retrying are exercised on every run.
    r = in_process.run("box", seed=1, selector="paper", grasp_failure_rate=0.6, grasp_failure_seed=1,
                       out_dir=str(tmp_path), log=lambda m: None)
    assert r["status"] == "DONE", r["detail"]
    assert r["regrasps"] >= 1
    assert r["injected_grasp_failures"] >= 1
    assert r["grasp_failures"] >= r["injected_grasp_failures"]     # every injected failure was seen
    assert r["coverage"] > 0.95 and r["f_score_5mm"] > 0.9
    saved = json.loads((tmp_path / "in_process.json").read_text())
    assert saved["status"] == "DONE" and (tmp_path / "model.ply").is_file()


def test_a_bad_object_is_a_clear_error(capsys):
    assert in_process.main(["no_such_object"]) == 1
    assert "unknown object 'no_such_object'" in capsys.readouterr().out
    r = in_process.run("no_such_object", log=lambda m: None)
    assert r["status"] == "ABORTED" and r["detail"].startswith("fault: reset: unknown object 'no_such_object'")
