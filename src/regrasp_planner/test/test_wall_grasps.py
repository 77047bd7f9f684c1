"""Grasps across a wall (a bowl's rim), which the hull grasps cannot have, and the skin that
stands in for the object near them."""
import fcl
import numpy as np
import pytest

from regrasp_planner.core.collision import convex
from regrasp_planner.core.grasps import Hull, grasp_candidates
from regrasp_planner.core.wall_grasps import WALL_DEPTH, HandVolumes, is_wall_grasp, skin, wall_grasp_candidates


@pytest.fixture(scope="module")
def bowl():
    from regrasp_sim.core.objects import load_object
    obj = load_object("bowl")
    return obj, obj.sample_surface(0.003, seed=1)


@pytest.fixture(scope="module")
def bowl_walls(planner, bowl):
    _, cloud = bowl
    hull = Hull.of(cloud)
    return hull, wall_grasp_candidates(cloud, planner.grippers["left"], hull, planner.placement, seed=0,
                                       max_com_offset=np.inf, min_support=0.0)


def test_a_bowl_is_taken_across_its_wall_near_the_rim(planner, bowl, bowl_walls):
    obj, cloud = bowl
    hull, cands = bowl_walls
    gm = planner.grippers["left"]
    assert len(cands) >= 4
    top = cloud[:, 2].max()
    deep = convex(hull.eroded_points(WALL_DEPTH))
    vols = HandVolumes(gm)
    for c in cands:
        assert c.wall and 0.012 <= c.width <= gm.max_width - 0.008
        # A fingertip deep inside the hull: a grasp the hull sampler cannot produce.
        assert is_wall_grasp(planner.placement, "left", c.pose, c.width, deep)
        # The closed hand holds no point of the bowl but at its pads, the open one none at all.
        pts_hand = (cloud - c.pose[:3, 3]) @ c.pose[:3, :3]
        assert not vols.hits(pts_hand, c.width, 0.0015, 0.003)
        assert not vols.hits(pts_hand, gm.max_width, 0.0015, 0.0015)
    # Most over the rim: the rim between the pads, where the wall ends and the fingers have room.
    rim = cloud[cloud[:, 2] > top - 0.003]
    b_axis = np.cross(gm.closing_axis, gm.approach_axis)

    def rim_between_pads(c):
        q = (rim - c.pose[:3, 3]) @ c.pose[:3, :3]
        wins = gm.fingertip_windows(c.width)
        lo_b, hi_b = min(w[1] for w in wins), max(w[2] for w in wins)
        lo_a, hi_a = min(w[3] for w in wins), max(w[4] for w in wins)
        y, b, a = q @ gm.closing_axis, q @ b_axis, q @ gm.approach_axis
        between = (np.abs(y) < 0.5 * c.width + 0.002) & (b > lo_b) & (b < hi_b) & (a > lo_a - 0.01) & (a < hi_a)
        return bool(np.any(between))

    over = [rim_between_pads(c) for c in cands]
    assert np.mean(over) >= 0.5, over


def test_wall_grasps_hold_the_bowl_in_the_sim(planner, bowl, bowl_walls):
    """The physics decides: the sim places the bowl in the hand at wall grasps and swings
    the arm and turns gravity through every direction (its reset's hold test)."""
    from regrasp_sim.core.world import TalosWorld
    obj, _ = bowl
    _, cands = bowl_walls
    surface = obj.sample_surface(0.003, seed=0)
    # The sim's own placement check is for convex-like objects (it counts the far wall between
    # the pads, and a box for the palm): of the candidates it places, try the first three.
    placeable = [c for c in cands if np.isfinite(TalosWorld.grasp_width(surface, c.pose)[0])][:3]
    assert len(placeable) == 3
    world = TalosWorld()
    held = []
    for c in placeable:
        world.reset(obj, "left", hand_in_object=c.pose, seed=0)
        ok, why = world._hold_test("left")
        held.append(ok)
    assert sum(held) >= 2, held


def test_wall_grasps_are_deterministic_for_a_seed(planner, bowl, bowl_walls):
    _, cloud = bowl
    hull, cands = bowl_walls
    again = wall_grasp_candidates(cloud, planner.grippers["left"], hull, planner.placement, seed=0,
                                  max_com_offset=np.inf, min_support=0.0)
    assert len(again) == len(cands)
    for a, b in zip(again, cands):
        np.testing.assert_array_equal(a.pose, b.pose)


def test_a_box_has_no_wall_grasps(planner, box_cloud):
    """Where the hull is the object every grasp is a hull grasp: nothing to add."""
    cloud = box_cloud(np.array([0.05, 0.07, 0.16]), n=3000)
    hull = Hull.of(cloud)
    assert wall_grasp_candidates(cloud, planner.grippers["left"], hull, planner.placement, seed=0,
                                 max_com_offset=np.inf) == []
    # ... and its hull grasps are not wall grasps.
    deep = convex(hull.eroded_points(WALL_DEPTH))
    for c in grasp_candidates(cloud, planner.grippers, planner.placement, max_candidates=10, seed=0):
        assert not is_wall_grasp(planner.placement, "left", c.pose, c.width, deep)


def test_the_skin_is_the_object_not_its_hull(bowl):
    _, cloud = bowl
    s = fcl.CollisionObject(skin(cloud), fcl.Transform())
    h = fcl.CollisionObject(convex(Hull.of(cloud).points), fcl.Transform())
    top = cloud[:, 2].max()

    def hits(o, center, size=0.02):
        box = fcl.CollisionObject(fcl.Box(size, size, size), fcl.Transform(np.eye(3), np.asarray(center, float)))
        return fcl.collide(o, box, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    inside = [0.0, 0.0, top - 0.02]          # a finger in the bowl, clear of its wall
    assert hits(h, inside) and not hits(s, inside)
    r_rim = np.linalg.norm(cloud[cloud[:, 2] > top - 0.002][:, :2], axis=1).mean()
    across = [r_rim, 0.0, top - 0.01]         # a finger through the wall
    assert hits(s, across) and hits(h, across)


def test_the_planner_hands_a_bowl_over_by_its_rim(planner, bowl):
    """The hull's grasps of a bowl put a fingertip on its rim or over its opening; with wall
    grasps the handover goes to a grasp across the wall."""
    from regrasp_planner.core.selectors import HeldGrasp
    from regrasp_sim.core.world import TalosWorld
    obj, cloud = bowl
    # The sim's reset grasp for seed 1: across the bowl's height, 75 mm (seed 0's takes the
    # rim itself and leaves one wall grasp beside it, with no handover).
    pose, width = TalosWorld.sample_grasp(obj, cloud, np.random.default_rng(1))
    current = HeldGrasp(pose, "left", width, 0)
    res = planner.plan_next_grasp(cloud, current, [current], "paper", seed=0)
    assert res.success, res.message
    assert any(p.node.wall for p in res.plans), res.message
    assert "fingertips off the model" not in res.message
