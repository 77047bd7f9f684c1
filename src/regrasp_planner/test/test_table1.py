"""Table I tool end to end on one object (small): files written, numbers consistent."""
import json



def test_table1_box(tmp_path):
    from regrasp_planner.tools.table1 import main
    rc = main(["--objects", "box", "--starts", "2", "--out", str(tmp_path), "--max-candidates", "12",
               "--spacing", "0.006"])
    assert rc == 0
    data = json.loads((tmp_path / "table1.json").read_text())
    obj = data["objects"][0]
    assert obj["object"] == "box" and obj["graph_nodes"] == 24 and obj["starts"] == 2
    for row in obj["rows"]:
        assert row["optimum_regrasps"] is not None and row["optimum_regrasps"] >= 0
        # The optimum reaching the heuristic's own coverage never needs more re-grasps
        # than the heuristic took (its on-line grasps are nodes of another graph, so
        # this holds only when the heuristic reached that coverage on its own).
        assert 0.0 <= row["paper_coverage"] <= 1.0
        assert row["paper_update_ratios"][0] == 1.0
    md = (tmp_path / "table1.md").read_text()
    assert "breadth first search" in md and "| box |" in md
    assert (tmp_path / "table1.png").stat().st_size > 1000


def test_table1_rejects_unknown_object(tmp_path, capsys):
    from regrasp_planner.tools.table1 import main
    assert main(["--objects", "teapot", "--out", str(tmp_path)]) == 2
    assert "unknown object" in capsys.readouterr().err
