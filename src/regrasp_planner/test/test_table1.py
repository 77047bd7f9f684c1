"""Table I tool: the selectors walk the known-shape graph knowing only what they observed, and
the breadth-first optimum at a selector's coverage never needs more re-grasps than it took."""
import json

import numpy as np
import pytest

R = 0.05          # update-ratio threshold of the runs below (the tool's default)


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    """A small Table I over two objects (24-node graphs), both selectors, one on-line start."""
    from regrasp_planner.tools.table1 import main
    out = tmp_path_factory.mktemp("table1")
    rc = main(["--objects", "box,mug", "--starts", "3", "--out", str(out), "--max-candidates", "12",
               "--spacing", "0.006", "--selectors", "paper,view_aware", "--online-starts", "1"])
    assert rc == 0
    return out, json.loads((out / "table1.json").read_text())


def test_optimum_at_a_selectors_coverage_never_exceeds_the_selector(table):
    _, data = table
    assert [o["object"] for o in data["objects"]] == ["box", "mug"]
    regrasped = 0
    for obj in data["objects"]:
        assert obj["starts"] == 3 and obj["graph_nodes"] == 24
        for row in obj["rows"]:
            assert row["optimum_regrasps"] is not None and row["optimum_exhaustive"]
            for name, w in row["selectors"].items():
                where = (obj["object"], row["start"], name)
                assert w["optimum_exhaustive"], where
                assert w["optimum_regrasps"] is not None and w["optimum_regrasps"] <= w["regrasps"], where
                assert w["gap"] == w["regrasps"] - w["optimum_regrasps"] >= 0, where
                # ... and reaching less than every coverable sample is never harder than reaching all.
                assert w["optimum_regrasps"] <= row["optimum_regrasps"], where
                regrasped += w["regrasps"] > 0
        for name, s in obj["selectors"].items():
            assert s["gap_min"] >= 0 and s["optimum_mean"] <= s["mean"]
    assert regrasped > 0          # the property was tested on walks that re-grasped
    for name, s in data["summary"]["selectors"].items():
        assert s["gap_min"] >= 0 and s["starts_with_gap"] == 6


def test_walks_are_walks_on_the_known_shape_graph_finished_by_the_update_ratio(table):
    out, data = table
    for obj in data["objects"]:
        graph = json.loads((out / "graphs" / f"{obj['object']}.json").read_text())
        edges = {tuple(sorted(e)) for e in graph["edges"]}
        for row in obj["rows"]:
            for name, w in row["selectors"].items():
                path = w["path"]
                assert path[0] == row["start"] and len(path) == w["regrasps"] + 1
                assert all(tuple(sorted(e)) in edges for e in zip(path, path[1:])), (obj["object"], name, path)
                assert len(w["update_ratios"]) == len(path) and w["update_ratios"][0] == 1.0
                if w["status"] == "DONE":
                    assert w["update_ratios"][-1] < R <= min(w["update_ratios"][:-1])
                assert 0.0 < w["coverage"] <= row["coverable"] + 1e-9


def test_outputs_hold_both_tables_and_the_figure(table):
    out, data = table
    md = (out / "table1.md").read_text()
    assert "one known-shape graph per object" in md and "| box | 24 |" in md
    assert "optimum at `view_aware`'s coverage" in md
    assert "## On-line variant (not Table I's protocol)" in md
    for obj in data["objects"]:
        assert obj["online"]["starts"] == 1
        assert set(obj["online"]["selectors"]) == {"paper", "view_aware"}
    assert (out / "table1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "table1.png").stat().st_size > 1000


@pytest.fixture(scope="module")
def box_graph():
    from regrasp_planner.core.planner import Planner, PlannerConfig
    from regrasp_planner.tools.table1 import ObjectBench, build_known_graph
    from regrasp_sim.core.objects import load_object
    from regrasp_common.core.robot import talos_srdf, talos_urdf
    small = Planner(talos_urdf(), talos_srdf(), PlannerConfig(max_candidates=12))
    bench = ObjectBench(small, load_object("box"), 0.006, 0.005, 0)
    return small, bench, build_known_graph(small, bench, 0)


def test_a_selector_sees_only_the_cloud_observed_along_its_walk(box_graph):
    from regrasp_planner.core import selectors
    from regrasp_planner.tools.table1 import choose_starts, walk_graph
    planner, bench, kg = box_graph
    seen_by = []

    @selectors.register_selector("_recording_test")
    class Recording:
        def rank(self, ctx):
            seen_by.append((ctx.graph, ctx.current, ctx.model_points.copy(), len(ctx.history)))
            return selectors.PaperSelector().rank(ctx)
    try:
        walks = [walk_graph(planner, bench, kg, s, "_recording_test", s, R, 0.005, 8)
                 for s in choose_starts(kg, 3, 0)]
    finally:
        del selectors._REGISTRY["_recording_test"]
    assert sum(w["regrasps"] for w in walks) > 0
    k = 0
    for w in walks:
        ranked_at = w["path"][:-1] if w["status"] in ("DONE", "MAX_REGRASPS") else w["path"]
        for step, node in enumerate(ranked_at):
            graph, current, cloud, held = seen_by[k]
            k += 1
            assert graph is kg.graph and current == node and held == step + 1
            union = np.zeros(len(bench.samples), bool)
            for i in w["path"][:step + 1]:
                union |= kg.seen[i]
            np.testing.assert_array_equal(cloud, bench.samples[union])   # what it saw, no more
    assert k == len(seen_by)


def test_the_prediction_finish_can_be_turned_off(box_graph):
    from regrasp_planner.tools.table1 import choose_starts, walk_graph
    planner, bench, kg = box_graph
    for s in choose_starts(kg, 3, 0):
        w = walk_graph(planner, bench, kg, s, "view_aware", s, R, 0.005, 8, finish_by_prediction=False)
        assert w["status"] != "DONE_PREDICTED"
        if w["status"] == "DONE":
            assert w["update_ratios"][-1] < R


def test_table1_rejects_unknown_objects_and_selectors(tmp_path, capsys):
    from regrasp_planner.tools.table1 import main, parse_objects
    assert main(["--objects", "teapot", "--out", str(tmp_path)]) == 2
    assert "unknown object 'teapot'" in capsys.readouterr().err
    assert main(["--objects", "corpus:9999", "--out", str(tmp_path)]) == 2
    assert main(["--objects", "box", "--selectors", "paper,oracle", "--out", str(tmp_path)]) == 2
    assert "unknown selector(s) ['oracle']" in capsys.readouterr().err
    assert main(["--objects", "box", "--starts", "0", "--out", str(tmp_path)]) == 2
    assert parse_objects("box, mug") == ["box", "mug"] and "toy_airplane" in parse_objects("all")
