"""hold_benchmark: the stability model's prediction against the sim's hold test, in process."""
import pytest

from regrasp_executive.benchmarks import hold_benchmark as hb


@pytest.fixture(scope="module")
def planner_and_world():
    from regrasp_common.core.robot import talos_srdf, talos_urdf
    from regrasp_planner.core.planner import Planner
    from regrasp_sim.core.world import TalosWorld
    return Planner(talos_urdf(), talos_srdf()), TalosWorld(talos_urdf())


def test_each_grasp_is_tried_in_the_sim_at_every_mass_and_its_margin_scales_with_it(planner_and_world):
    planner, world = planner_and_world
    rows = hb.trials_for("corpus:1", planner, world, per_object=2, seed=0, min_margin=0.0, mass_scales=(1.0, 4.0))
    tried = [r for r in rows if "margin" in r]
    assert len(tried) == 4, rows
    for light, heavy in zip(tried[0::2], tried[1::2]):
        assert heavy["mass"] == pytest.approx(4.0 * light["mass"], rel=1e-3)
        if light["margin"] > -1.0:   # a grasp that touches: (1 + margin) is proportional to 1 / mass
            assert 1.0 + heavy["margin"] == pytest.approx((1.0 + light["margin"]) / 4.0, rel=0.02, abs=2e-3)
        assert heavy["predicted"] == ("unscored" if heavy["margin"] <= -1 else
                                      "hold" if heavy["nominal"] >= 0.0 else "slip")
        assert heavy["nominal"] >= heavy["margin"]       # the center-of-mass bound only lowers it
    assert all(r["outcome"] in ("held", "slipped", "fell", "not placed") for r in tried)
    assert any(r["outcome"] in ("held", "slipped", "fell") for r in tried), rows   # the sim ran some
    table = hb.confusion(rows)
    assert sum(sum(v.values()) for v in table.values()) == sum(r["outcome"] != "not placed" for r in tried)
    assert "| predicted hold |" in hb.render(table)


def test_a_planned_grasp_is_backed_off_only_out_of_the_palm_keep_out(planner_and_world):
    import numpy as np
    from regrasp_sim.core.objects import load_object
    planner, world = planner_and_world
    gm = planner.grippers["left"]
    pts = load_object("corpus:1").sample_surface(0.003, seed=0)
    c = 0.5 * (pts.min(0) + pts.max(0))
    # Hand far from the object: nothing between the pads, refused whatever the back-off.
    far = np.eye(4)
    far[:3, 3] = c + np.array([0.0, 0.0, 1.0])
    assert hb.placeable(world, pts, far, gm.approach_axis) == (None, None)
