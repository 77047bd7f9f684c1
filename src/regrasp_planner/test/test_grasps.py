"""Grasp candidates on a box: antipodal, within the opening, collision-free, deterministic."""
import numpy as np
import pytest

from regrasp_planner.core.collision import convex
from regrasp_planner.core.grasps import GraspError, Hull, grasp_candidates

SIZE = np.array([0.05, 0.07, 0.16])     # two sides fit the gripper, the long one does not


@pytest.fixture(scope="module")
def box_grasps(planner, box_cloud):
    cloud = box_cloud(SIZE)
    return cloud, grasp_candidates(cloud, planner.grippers, planner.placement, max_candidates=30, seed=4)


def test_box_grasps_are_antipodal_and_fit(planner, box_grasps):
    cloud, cands = box_grasps
    g = planner.grippers["left"]
    assert len(cands) >= 10
    for c in cands:
        p1, p2 = c.contacts
        axis = (p1 - p2) / np.linalg.norm(p1 - p2)
        k = int(np.argmax(np.abs(axis)))
        assert abs(axis[k]) > np.cos(np.arctan(0.4))           # across a pair of opposite faces
        assert k in (0, 1)                                       # never across the 160 mm side
        np.testing.assert_allclose(np.abs([p1[k], p2[k]]), SIZE[k] / 2, atol=2e-3)   # on the faces
        assert 0 < c.width <= g.max_width and abs(c.width - SIZE[k]) < 0.01
        # Fingers close along the contact line, extend along the approach direction.
        R = c.pose[:3, :3]
        assert abs(abs(R @ g.closing_axis @ axis) - 1) < 1e-6
        np.testing.assert_allclose(R @ g.approach_axis, c.approach, atol=1e-9)
        center = R @ g.grasp_center_for_width(c.width) + c.pose[:3, 3]
        np.testing.assert_allclose(center, 0.5 * (p1 + p2), atol=1e-6)
        assert c.score >= 0


def test_box_grasps_do_not_enter_the_hull(planner, box_grasps):
    cloud, cands = box_grasps
    hull = Hull.of(cloud)
    # Touching within 2 mm is contact (finger links' hulls bulge); deeper is collision.
    geom = convex(hull.eroded_points(0.002))
    assert not any(planner.placement.gripper_hits_object("left", c.pose, c.width, geom) for c in cands)
    # A grasp pushed 4 cm deeper (palm towards the object) enters it.
    deeper = []
    for c in cands:
        T = c.pose.copy()
        T[:3, 3] += 0.04 * c.approach
        deeper.append(planner.placement.gripper_hits_object("left", T, c.width, geom))
    assert sum(deeper) >= 0.8 * len(cands)


def test_deduplicated_and_deterministic(planner, box_grasps):
    cloud, cands = box_grasps
    again = grasp_candidates(cloud, planner.grippers, planner.placement, max_candidates=30, seed=4)
    assert [c.width for c in again] == [c.width for c in cands]
    assert all(np.array_equal(a.pose, b.pose) for a, b in zip(again, cands))
    for i, a in enumerate(cands):
        for b in cands[i + 1:]:
            assert not np.allclose(a.pose, b.pose, atol=1e-3)


def test_bad_clouds(planner, box_cloud):
    with pytest.raises(GraspError, match="too big for the gripper"):
        grasp_candidates(box_cloud([0.2, 0.25, 0.3]), planner.grippers, planner.placement)
    with pytest.raises(GraspError, match="points"):
        grasp_candidates(np.zeros((3, 3)), planner.grippers, planner.placement)
    with pytest.raises(GraspError, match="degenerate"):
        flat = box_cloud([0.05, 0.07, 0.0])
        grasp_candidates(flat, planner.grippers, planner.placement)


def test_contact_lines_pass_near_the_center_of_mass(planner, box_grasps):
    cloud, cands = box_grasps
    centroid = Hull.of(cloud).centroid
    for c in cands:
        p1, p2 = c.contacts
        u = (p1 - p2) / np.linalg.norm(p1 - p2)
        d = (centroid - p2) - ((centroid - p2) @ u) * u
        assert np.linalg.norm(d) <= 0.035 + 1e-9


def test_rim_grasps_on_a_bowl_score_lower_than_broad_grasps(planner):
    """Paper Fig. 7 fails on thin rims: a bowl (150 mm wide, 4 mm wall) can only be taken
    across its height, with a fingertip on the rim or over the opening. Those fingertips
    cover little of their face, so every such grasp scores below the box's face grasps;
    fingertips over the opening (nothing there) score zero and are dropped by default."""
    from regrasp_planner.core.grasps import contact_support
    from regrasp_sim.core.objects import load_object
    gm = planner.grippers["left"]
    bowl = load_object("bowl").sample_surface(0.003, seed=1)
    rim = grasp_candidates(bowl, planner.grippers, planner.placement, max_candidates=30, seed=0,
                           min_support=0.0, max_com_offset=np.inf)
    top = bowl[:, 2].max()
    assert rim and all(np.any(c.contacts[:, 2] > top - 0.003) for c in rim)   # all touch the rim plane
    rim_support = [contact_support(bowl, c.pose, gm, c.width).min() for c in rim]
    assert max(rim_support) < 0.2
    assert any(s == 0.0 for s in rim_support)          # a fingertip over the opening
    assert all(c.score == 0.0 for c, s in zip(rim, rim_support) if s == 0.0)
    box_cloud = load_object("box").sample_surface(0.003, seed=1)
    box = grasp_candidates(box_cloud, planner.grippers, planner.placement, max_candidates=30, seed=0)
    box_support = [contact_support(box_cloud, c.pose, gm, c.width).min() for c in box]
    assert np.median(box_support) > 0.4
    assert max(c.score for c in rim) < np.median([c.score for c in box])
    # By default the weakest (a fingertip on nothing) never become candidates; without the
    # fallback a bowl yields none at a strict threshold, with the reason.
    kept = grasp_candidates(bowl, planner.grippers, planner.placement, max_candidates=30, seed=0,
                            max_com_offset=np.inf)
    assert all(contact_support(bowl, c.pose, gm, c.width).min() >= 0.12 for c in kept)
    with pytest.raises(GraspError, match="broad contact"):
        grasp_candidates(bowl, planner.grippers, planner.placement, max_candidates=30, seed=0,
                         max_com_offset=np.inf, min_support=0.3, weak_fallback=False)


def test_hull_centroid_is_the_solid_centroid_not_the_vertex_mean(planner):
    """The contact-line limit is measured from the hull's centroid, the estimate of the
    unknown center of mass. A cloud's hull has many vertices where the surface curves and
    few on flat faces, so their mean is pulled to the curved parts (a bottle's shoulder and
    neck: 31 mm from the box center); the solid's centroid is where the volume is."""
    from regrasp_planner.core.grasps import solid_centroid
    # A box sampled densely on one face only: vertex mean pulled there, the solid's not.
    rng = np.random.default_rng(0)
    corners = np.array([[x, y, z] for x in (-0.03, 0.03) for y in (-0.05, 0.05) for z in (-0.08, 0.08)])
    face = np.c_[rng.uniform(-0.03, 0.03, 400), rng.uniform(-0.05, 0.05, 400), np.full(400, 0.08)]
    edge = np.c_[np.full(200, 0.03), np.full(200, 0.05), rng.uniform(-0.08, 0.08, 200)]
    h = Hull.of(np.vstack([corners, face, edge]))
    np.testing.assert_allclose(h.centroid, [0, 0, 0], atol=1e-9)
    # A closed tetrahedron: the centroid of its solid is the mean of its corners.
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    np.testing.assert_allclose(solid_centroid(tet, faces), tet.mean(0), atol=1e-12)
    # On the bottle the solid centroid is within 20 mm of the box center, the vertex mean is not.
    from regrasp_sim.core.objects import load_object
    bottle = load_object("bottle").sample_surface(0.003, seed=1)
    hb = Hull.of(bottle)
    assert np.linalg.norm(hb.centroid) < 0.02 < np.linalg.norm(hb.points.mean(0) - hb.centroid) + 0.02


def test_grasps_go_as_deep_into_the_hand_as_the_hull_lets_them(planner):
    """Same contacts, the hand moved along its fingers onto them: deeper placements first
    (the object's bulk past the contact line pivots out of the fingers), each still clear of
    the hull, and never deeper than the deepest offset tried."""
    from regrasp_sim.core.objects import load_object
    gm = planner.grippers["left"]
    cloud = load_object("bottle").sample_surface(0.003, seed=1)
    hull = Hull.of(cloud)
    hull_geom = convex(hull.eroded_points(0.002))

    def depth(c):   # contacts' midpoint along the fingers, from the pad centers (+: nearer the palm)
        mid = np.linalg.inv(c.pose) @ np.r_[c.contacts.mean(0), 1.0]
        return float((gm.grasp_center_for_width(c.width) - mid[:3]) @ gm.approach_axis)

    flat = grasp_candidates(cloud, planner.grippers, planner.placement, max_candidates=20, seed=0)
    deep = grasp_candidates(cloud, planner.grippers, planner.placement, max_candidates=20, seed=0,
                            depths=(0.02, 0.01, 0.0))
    assert all(abs(depth(c)) < 1e-6 for c in flat)
    d = np.array([depth(c) for c in deep])
    assert np.all(np.isclose(d[:, None], [0.0, 0.01, 0.02], atol=1e-6).any(axis=1))
    assert (d > 0).mean() > 0.5
    for c in deep:
        assert not planner.placement.gripper_hits_object("left", c.pose, c.width, hull_geom)


def test_grasps_with_the_bulk_past_the_fingers_are_weak(planner):
    """A round body held on its palm side (centroid past the contacts, towards the
    fingertips) is squeezed out of the pads: such grasps are kept only as a fallback."""
    from regrasp_sim.core.objects import load_object
    gm = planner.grippers["left"]
    cloud = load_object("spray_bottle").sample_surface(0.003, seed=1)
    hull = Hull.of(cloud)

    def overhang(c):
        com = (np.linalg.inv(c.pose) @ np.r_[hull.centroid, 1.0])[:3]
        return float((com - gm.grasp_center_for_width(c.width)) @ gm.approach_axis)

    free = grasp_candidates(cloud, planner.grippers, planner.placement, max_candidates=30, seed=0,
                            min_support=0.0, max_com_offset=np.inf)
    assert max(overhang(c) for c in free) > 0.01
    held = grasp_candidates(cloud, planner.grippers, planner.placement, max_candidates=30, seed=0,
                            min_support=0.0, max_com_offset=np.inf, max_overhang=0.01, weak_fallback=False)
    assert held and all(overhang(c) <= 0.01 + 1e-9 for c in held)
