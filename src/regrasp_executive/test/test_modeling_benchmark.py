"""The modeling benchmark's table: each failure's cause from what a session recorded,
plan_next_grasp call times from its transitions, incremental JSON/table/plot."""
from __future__ import annotations

import json

import pytest

from regrasp_executive.benchmarks import modeling_benchmark as mb


def _summary(status, detail, regrasps=1, coverage=0.99, f=0.97, transitions=()):
    return {"status": status, "detail": detail, "regrasps": regrasps, "coverage": coverage, "f_score_5mm": f,
            "grasp_failures": 0, "views_captured": 12, "wall_time_s": 100.0, "transitions": list(transitions)}


@pytest.mark.parametrize("summary, cause", [
    (_summary("DONE", "update ratio 0.0300 < r = 0.05 after 2 re-grasps"), ""),
    (_summary("DONE", "update ratio 0.0630 < r = 0.1 after 1 re-grasps", coverage=0.90), "stopped short"),
    (_summary("DONE", "no candidate's views would add more than u = 0.01 < r = 0.05", f=0.92), "inaccurate"),
    (_summary("GAVE_UP", "no grasp candidate left on the observation graph: every antipodal grasp on the hull "
                         "overlaps the hand holding the object", regrasps=0, coverage=0.70), "no second grasp"),
    (_summary("GAVE_UP", "no grasp candidate left on the observation graph: none reachable", regrasps=2),
     "no next grasp"),
    (_summary("GAVE_UP", "every handover candidate failed in 3 plans (7 grasp failures)"), "handovers failed"),
    (_summary("GAVE_UP", "re-grasp limit 8 reached (update ratio 0.0800)"), "re-grasp limit"),
    (_summary("ABORTED", "object lost: the object slipped out of both hands when the left hand loosened its grip"),
     "dropped"),
    (_summary("ABORTED", "object lost: the object slipped out of the right hand during the view tour"), "dropped"),
    (_summary("ABORTED", "object lost: the object moved in the right hand at the handover: none of its 6 views "
                         "registered with the model"), "moved at handover"),
    (_summary("ABORTED", "fault: sim reset: object 'flat' slipped out of the left hand during reset (no pad "
                         "contact on both sides after settling, moved 240 mm); try another grasp or seed",
              regrasps=0, coverage=None), "slipped at reset"),
    (_summary("ABORTED", "fault: sim reset: object 'big' too big for the gripper: narrowest width 90.0 mm > "
                         "85.0 mm", regrasps=0, coverage=None),
     "refused: object 'big' too big for the gripper: narrowest width 90.0 mm > 85.0 mm"),
    (_summary("ABORTED", "fault: sim reset: node(s) gone: regrasp_sim (no /joint_states)", regrasps=0), "fault"),
    (_summary("ABORTED", "fault: only 2 reachable views for the left hand", regrasps=0), "no views"),
    (_summary("ABORTED", "cancelled by request"), "cancelled"),
    (_summary("ABORTED", "internal error: KeyError: 'x'"), "internal error"),
])
def test_failure_cause_from_the_recorded_reason(summary, cause):
    assert mb.failure_cause(summary) == cause


def test_refusals_and_missing_summaries():
    progress = ("accepted=False session_id= message=\"fruit 45 mm across: a second grasp beside this one "
                "needs 60 mm (object 'corpus:7')\"\n")
    why = mb.refusal_message(progress)
    assert why == "fruit 45 mm across: a second grasp beside this one needs 60 mm (object 'corpus:7')"
    assert mb.failure_cause(None, why, 2) == f"refused: {why}"
    assert mb.refusal_message("accepted=True session_id=s1 message='started'\n[ 0.1 s] RESETTING") is None
    assert mb.failure_cause(None, None, 3) == "timeout"
    assert mb.failure_cause(None, None, 1) == "no summary"
    # A session stopped at the benchmark's timeout (cancelled) counts as a timeout.
    assert mb.failure_cause(_summary("ABORTED", "cancelled by request"), None, 3) == "timeout"


def test_plan_call_times_are_the_time_in_plan_next_grasp():
    tr = [{"t": 1.0, "to": "RESETTING"}, {"t": 5.0, "to": "OBSERVE"}, {"t": 30.0, "to": "CHECK_FINISH"},
          {"t": 31.0, "to": "PLAN_NEXT_GRASP"}, {"t": 33.5, "to": "HANDOVER"},
          {"t": 40.0, "to": "PLAN_NEXT_GRASP"}, {"t": 41.25, "to": "HANDOVER"}, {"t": 50.0, "to": "OBSERVE"},
          {"t": 70.0, "to": "CHECK_FINISH"}, {"t": 70.5, "to": "PLAN_NEXT_GRASP"}, {"t": 74.5, "to": "DONE"}]
    assert mb.plan_call_times({"transitions": tr}) == pytest.approx([2.5, 1.25, 4.0])
    assert mb.plan_call_times({"transitions": []}) == []


def test_planner_log_times(tmp_path):
    log = tmp_path / "planner_node.log"
    log.write_text("[INFO] [1.0] [regrasp_planner]: plan_next_grasp: 5 handovers (paper) (1.25 s)\n"
                   "[INFO] [2.0] [regrasp_planner]: robot ready\n"
                   "[INFO] [3.0] [regrasp_planner]: plan_next_grasp: no candidate (0.40 s)\n")
    assert mb.planner_log_times(log) == [1.25, 0.4]
    assert mb.planner_log_times(tmp_path / "missing.log") == []


def _session(tmp_path, name, summary=None, progress="accepted=True session_id=s message='ok'\n"):
    d = tmp_path / name
    d.mkdir()
    if summary is not None:
        (d / "summary.json").write_text(json.dumps(summary))
    (tmp_path / f"{name}.progress.txt").write_text(progress)
    return d


def test_outputs_are_written_for_the_rows_so_far_and_can_be_rebuilt(tmp_path):
    tr = [{"t": 0.0, "to": "PLAN_NEXT_GRASP"}, {"t": 2.0, "to": "HANDOVER"}]
    good = _session(tmp_path, "corpus_0", _summary("DONE", "update ratio 0.01 < r", transitions=tr))
    short = _session(tmp_path, "corpus_1", _summary("DONE", "update ratio 0.06 < r", coverage=0.9))
    refused = _session(tmp_path, "corpus_2", None, "accepted=False session_id= message='too small: 40 mm'\n")
    rows = [mb.collect_row("corpus:0", good, tmp_path / "corpus_0.progress.txt", 0, 100.0),
            mb.collect_row("corpus:1", short, tmp_path / "corpus_1.progress.txt", 0, 90.0)]
    meta = {"selector": "", "seed": 0, "objects": ["corpus:0", "corpus:1", "corpus:2"], "targets": mb.TARGETS}
    md = mb.write_outputs(tmp_path, rows, meta)
    data = json.loads((tmp_path / "modeling.json").read_text())
    assert [r["cause"] for r in data["rows"]] == ["", "stopped short"]
    assert data["meta"]["aggregate"]["within_targets"] == 1
    assert data["meta"]["aggregate"]["plan_next_grasp"] == {"calls": 1, "median_s": 2.0, "max_s": 2.0}
    assert "2 of 3 objects run" in md and "| stopped short |" in md and "| corpus:1 (mug) |" in md
    assert (tmp_path / "modeling.png").stat().st_size > 1000
    # A third row later: the files hold all three; --tabulate rebuilds them from the sessions.
    rows.append(mb.collect_row("corpus:2", refused, tmp_path / "corpus_2.progress.txt", 2, 3.0))
    mb.write_outputs(tmp_path, rows, meta)
    assert mb.tabulate(tmp_path) == 0
    data = json.loads((tmp_path / "modeling.json").read_text())
    assert [r["status"] for r in data["rows"]] == ["DONE", "DONE", "REFUSED"]
    assert data["rows"][2]["cause"] == "refused: too small: 40 mm"
    assert data["meta"]["aggregate"]["causes"] == {"stopped short": 1, "refused": 1}


def test_bad_object_spec_is_refused_before_anything_starts(tmp_path, capsys):
    assert mb.main(["--objects", "mug,teapot", "--out", str(tmp_path / "b")]) == 2
    assert "unknown object 'teapot'" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_session_dir_names():
    assert mb._session_dir_name("corpus:12") == "corpus_12"
    assert mb._session_dir_name("/data/meshes/open can.ply") == "open_can"
    assert mb._session_dir_name("mug") == "mug"
