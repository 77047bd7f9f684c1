"""Planner core: views per node (cached), next grasp plans, and bad input."""

import numpy as np
import pytest

from regrasp_planner.core.planner import PlannerInputError
from regrasp_planner.core.selectors import HeldGrasp


@pytest.fixture(scope="module")
def scene(planner, box_cloud):
    g = planner.grippers["left"]
    cloud = box_cloud([0.10, 0.05, 0.14]) + g.grasp_center_for_width(0.05)   # object frame = hand frame
    return cloud, HeldGrasp(np.eye(4), "left", 0.05, 0)


def test_plan_views_answers_once_per_grasp(planner, scene):
    """The views of a grasp are planned once and answered again from the cache (both the
    executive's view request and the planner's own next-grasp search ask for them); their
    speed is the benchmarks' business."""
    cloud, cur = scene
    other = HeldGrasp(np.eye(4), "right", 0.05, 0)
    nv = planner.plan_views(other, None, cloud)
    assert 5 <= nv.count <= 20 and nv.count + len(nv.unreachable) == 20
    assert all(0 <= v.visible_fraction <= 1 and v.distance >= 0.5 - 1e-3 for v in nv.reachable)
    assert planner.plan_views(other, None, cloud) is nv


def test_plan_next_grasp(planner, scene):
    cloud, cur = scene
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1)
    assert r.success, r.message
    p = r.plans[0]
    assert p.node.arm == "right"
    assert not planner.placement.grippers_collide("left", cur.pose, 0.05, "right", p.node.pose, p.node.width)
    # The handover posture holds both grasps on one object.
    q = p.q_handover
    TL, TR = planner.robot.hand_pose(q, "left"), planner.robot.hand_pose(q, "right")
    E = np.linalg.inv(TL) @ TR @ np.linalg.inv(p.node.pose)    # = inv(G_left) when exact
    np.testing.assert_allclose(E, np.linalg.inv(cur.pose), atol=1.2e-2)   # IK tolerance: 1 mm, 0.01 rad
    assert p.expected_gripper_position == pytest.approx(planner.grippers["right"].position_for_width(p.node.width))
    # Deterministic per seed.
    r2 = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1)
    np.testing.assert_allclose(r2.plans[0].node.pose, p.node.pose)


def test_bad_input_gives_clear_answers(planner, scene, box_cloud):
    cloud, cur = scene
    cases = [
        (np.zeros((0, 3)), cur, [cur], "paper", "no candidate"),
        (cloud[:4], cur, [cur], "paper", "no candidate"),
        (box_cloud([0.3, 0.3, 0.3]), cur, [cur], "paper", "too big"),
        (cloud, cur, [cur], "wishful", "unknown selector"),
        (cloud, cur, [HeldGrasp(np.eye(4), "left", 0.05, 123456)], "paper", "unknown node"),
        (cloud, cur, [HeldGrasp(np.zeros((4, 4)), "left", 0.05)], "paper", "not a valid"),
        (cloud, HeldGrasp(np.eye(4), "third", 0.05), [], "paper", "unknown arm"),
    ]
    for pts, c, hist, sel, msg in cases:
        r = planner.plan_next_grasp(pts, c, hist, sel)
        assert not r.success and msg in r.message, r.message
        assert r.plans == []


def test_model_cleaning_drops_outliers_and_hand_points(planner, scene, box_cloud):
    from regrasp_planner.core.model_cleaning import clean_model
    _, cur = scene
    # A box held by the pads, clear of the palm and the inner finger links.
    cloud = box_cloud([0.10, 0.05, 0.10]) + planner.grippers["left"].grasp_center_for_width(0.05) + [0, 0, -0.03]
    hand = planner.hand_in_object(cur)
    palm = np.mean(hand[0], axis=0)                                   # inside the palm piece
    stray = np.array([[0.3, 0.3, 0.3], [-0.2, 0.1, 0.4]])             # isolated speckle
    blob = palm + np.random.default_rng(0).normal(0, 0.002, (20, 3))  # self-filter leftovers on the hand
    clean = clean_model(np.vstack([cloud, stray, blob]), hand)
    # The object stays (only what the fingertip pads cover, within the margin, goes).
    assert len(clean) >= 0.8 * len(cloud)
    assert all((np.linalg.norm(clean - s, axis=1) > 1e-9).all() for s in stray)
    assert (np.linalg.norm(clean - palm, axis=1) > 0.005).all()


def test_model_cleaning_drops_the_fringe_a_hand_cut_leaves(planner, scene, box_cloud):
    """A self-filter leftover reaching just past the holding hand's margin keeps its
    neighbours until the hand is cut out, then stands alone: it must go with the hand, or it
    sets where a planned pad stops (a grasp planned on one point closes on something else)."""
    from scipy.spatial import ConvexHull
    from regrasp_planner.core.model_cleaning import clean_model, inside_pieces
    _, cur = scene
    cloud = box_cloud([0.10, 0.05, 0.10]) + planner.grippers["left"].grasp_center_for_width(0.05) + [0, 0, -0.03]
    hand = planner.hand_in_object(cur)
    center = cloud.mean(0)
    # The hand's outer face most away from the object (the wrist's top): the leftover is far from it.
    faces = [(v, e) for v in hand for e in ConvexHull(v).equations]
    piece, e = max(faces, key=lambda f: -(f[1][:3] @ center + f[1][3]))   # the plane farthest from it
    n, off = e[:3], e[3]
    on_face = piece.mean(0) - (piece.mean(0) @ n + off) * n
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    layers = [on_face + d * n + i * u + j * v for d in (0.0, 0.002, 0.004, 0.006)
              for i in (-0.002, 0.0, 0.002) for j in (-0.002, 0.0, 0.002)]
    tip = on_face + 0.0086 * n                                       # just past the 8 mm margin
    assert np.linalg.norm(cloud - tip, axis=1).min() > 0.02
    assert inside_pieces(np.array(layers), hand, 0.008).all() and not inside_pieces(tip[None], hand, 0.008).any()
    clean = clean_model(np.vstack([cloud, layers, tip]), hand, margin=0.008)
    assert (np.linalg.norm(clean - tip, axis=1) > 1e-9).all()
    assert len(clean) >= 0.8 * len(cloud)


def test_plan_views_after_the_object_slipped_out(planner, scene):
    """Regression (box session, seed 0): after a handover whose taker lost the object its
    fingers closed fully (-0.96 rad). That measured posture was flagged as a self collision
    of the closed hand, so plan_views answered "no view reachable". Views do not depend on
    how far the other (free) hand is closed, and an empty holding hand is reported as such."""
    cloud, cur = scene
    robot = planner.robot
    q = planner.rest_configuration()
    gl, gr = planner.grippers["left"], planner.grippers["right"]
    q[robot.q_index(gl.joint)] = gl.position_for_width(cur.width)     # holding the object
    base = planner.plan_views(cur, q, cloud, seed=3)
    assert base.count >= 5
    q_free_closed = q.copy()
    q_free_closed[robot.q_index(gr.joint)] = gr.closed_position      # free hand closed on nothing
    nv = planner.plan_views(cur, q_free_closed, cloud, seed=3)
    assert nv.count == base.count
    q_empty = q.copy()
    q_empty[robot.q_index(gl.joint)] = gl.closed_position             # holding hand closed on nothing
    with pytest.raises(PlannerInputError, match="not in the left hand"):
        planner.plan_views(cur, q_empty, cloud, seed=3)
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1, q=q_empty)   # an answer, not a raise
    assert not r.success and "not in the left hand" in r.message and r.plans == []


def test_graph_views_are_the_views_after_the_handover(planner, scene):
    """The views a node promises at selection time are planned for the configuration
    plan_views sees after the handover (receiver at the handover posture holding at the
    grasp width, giver open and parked), not for the posture before it."""
    from regrasp_planner.core.grasps import Hull
    from regrasp_common.core.robot import PARKED
    cloud, cur = scene
    robot = planner.robot
    q = planner.rest_configuration()
    q[robot.q_index("arm_left_4_joint")] = robot.upper[robot.q_index("arm_left_4_joint")] + 0.004  # encoder bias
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=2, q=q)
    assert r.success, r.message
    pts = planner.cleaned(cloud, cur)
    hull = Hull.of(pts)
    for p in r.plans[:2]:
        # Every posture the executive will command is inside the joint limits.
        for posture in (p.handover, p.approach, p.retreat):
            assert robot.within_limits(robot.configuration(p.joint_names, list(posture)))
        qa = planner.after_handover(p.q_handover, p.node)
        giver = "left"
        assert all(qa[robot.q_index(f"arm_{giver}_{k}_joint")] == pytest.approx(PARKED.get(f"arm_{giver}_{k}_joint", 0))
                   for k in range(1, 8))
        assert qa[robot.q_index(planner.grippers["right"].joint)] == pytest.approx(
            planner.grippers["right"].position_for_width(p.node.width))
        promised = planner._node_views(r.graph, p.node.index, q, pts, hull)
        got = planner.plan_views(HeldGrasp(p.node.pose, p.node.arm, p.node.width, p.node.grasp_id), qa, cloud)
        assert promised.count > 0 and got.count == promised.count


def _leftovers(planner, grasp, cloud, n=300, seed=0):
    """Self-filter leftovers: points of the hand that held the object at `grasp`, outside
    the object (the cloud's bounding box), in the object frame."""
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(seed)
    lo, hi = cloud.min(0), cloud.max(0)
    out = []
    for v in planner.hand_in_object(grasp):
        tri = Delaunay(v)
        p = rng.uniform(v.min(0), v.max(0), (4000, 3))
        p = p[(tri.find_simplex(p) >= 0) & ~np.all((p > lo - 0.004) & (p < hi + 0.004), axis=1)]
        out.append(p)
    p = np.concatenate(out)
    return p[rng.choice(len(p), size=min(n, len(p)), replace=False)]


def test_earlier_hands_are_cleaned_from_the_model(planner, scene):
    """Regression (can session): after handovers the model keeps the self-filter leftovers
    of every hand that held it, at that hand's old placement; only the current hand's were
    removed, so the hull grew with each handover (wider, fewer candidates, then none)."""
    cloud, first = scene
    r = planner.plan_next_grasp(cloud, first, [first], "paper", seed=1)
    assert r.success, r.message
    n = r.plans[0].node
    cur = HeldGrasp(n.pose, n.arm, n.width, n.grasp_id)          # the right hand holds it now
    junk = _leftovers(planner, first, cloud)
    assert len(junk) > 100
    model = np.vstack([cloud, junk])
    kept = planner.cleaned(model, cur, [first, cur])
    assert len(kept) >= 0.8 * len(planner.cleaned(cloud, cur))      # most of the surface it touched stays
    lo, hi = cloud.min(0) - 0.004, cloud.max(0) + 0.004
    assert np.all((kept > lo) & (kept < hi))                      # nothing of the old hand is left
    r2 = planner.plan_next_grasp(model, cur, [first, cur], "paper", seed=2)
    assert r2.success, r2.message
    # The hull is the box's: the only graspable width is its 50 mm side.
    assert all(abs(nd.width - 0.05) < 0.006 for nd in r2.graph.nodes[1:]), sorted(nd.width for nd in r2.graph.nodes)
    # plan_views of the grasp just issued sees the same cleaned model as the graph did.
    p = r2.plans[0]
    g = HeldGrasp(p.node.pose, p.node.arm, p.node.width, p.node.grasp_id)
    assert planner.plan_views(g, planner.after_handover(p.q_handover, p.node), model).count > 0


def test_giver_release_touching_the_object_keeps_the_taker_paths_checked(planner, scene, monkeypatch):
    """A deep giver grasp whose opening fingertips touch the object (every box handover from
    the sim's reset grasp) must not also drop the taker's path checks: an unchecked
    approach brushed the box and turned it 33 deg in the giver's hand."""
    import sys
    cloud, cur = scene
    real = planner.collision.attached_collisions

    def release_always_touches(q, attached=()):
        if sys._getframe(1).f_code.co_name == "plan":    # the opened giver at the handover
            return [("attached:hand", "gripper_finger")]
        return real(q, attached)

    monkeypatch.setattr(planner.collision, "attached_collisions", release_always_touches)
    checked_paths = []
    plan = type(planner.handovers).plan

    def spy(self, *a, **k):
        p = plan(self, *a, **k)
        if p is not None:
            checked_paths.append(a[5] if len(a) > 5 else k.get("check_paths", "all"))
        return p

    monkeypatch.setattr(type(planner.handovers), "plan", spy)
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1)
    assert r.success, r.message
    assert "opening fingers may touch the object" in r.message
    assert checked_paths and all(c == "all" for c in checked_paths), checked_paths


def test_holding_hand_is_where_its_fingers_are(planner, scene):
    """Regression (mug e2e, code -4): the sim's reset grasp of the mug reports 84.5 mm while
    the fingers close on the 76 mm body. Planned beside the reported width, the taker's
    fingertips met the giver's; the measured fingers decide when they are narrower."""
    cloud, cur = scene
    g = planner.grippers["left"]
    wide = HeldGrasp(cur.pose, "left", 0.065, 0)
    q = planner.rest_configuration()
    q[planner.robot.q_index(g.joint)] = g.position_for_width(0.05)
    assert planner._held_width(wide, q) == pytest.approx(0.05, abs=5e-4)
    assert planner._held_width(wide, None) == pytest.approx(0.065)
    q[planner.robot.q_index(g.joint)] = g.position_for_width(0.08)      # wider than the grasp: its width
    assert planner._held_width(wide, q) == pytest.approx(0.065)
    q[planner.robot.q_index(g.joint)] = g.position_for_width(0.05)
    r = planner.plan_next_grasp(cloud, wide, [wide], "paper", seed=1, q=q)
    assert r.success, r.message
    assert r.graph.nodes[0].width == pytest.approx(0.05, abs=5e-4)


def test_hands_are_checked_against_each_other_where_they_meet_the_object(planner):
    """The stretches where a hand may touch the object (the taker's last one in, the giver's
    first one out) are still checked against the robot: a fingertip that meets the other
    hand's stops the motion (the sim's code -4). The hand in the thigh at the end of a
    motion is found with the end exempt from the object checks."""
    robot = planner.robot
    qa = planner.rest_configuration()
    qb = robot.neutral()
    qb[robot.q_index(planner.grippers["left"].joint)] = planner.grippers["left"].closed_position
    assert planner.collision.self_collisions(qb) and not planner.collision.self_collisions(qa)
    assert not planner.handovers.path_clear(qa, qb, [], skip_end=0.15)
    assert not planner.handovers.path_clear(qb, qa, [], skip_start=0.15)
    assert planner.handovers.path_clear(qa, qa, [], skip_end=0.15)


def test_firm_grasps_keep_the_selectors_order_and_the_rest_follow_steadiest_first():
    from regrasp_planner.core.graph import Node
    from regrasp_planner.core.planner import firm_first
    from regrasp_planner.core.stability import Hold
    margins = {1: 0.4, 2: 2.5, 3: -0.2, 4: 1.0, 5: None, 6: 0.9}
    nodes = {i: Node(i, i, "right", np.eye(4), 0.05,
                     hold=None if m is None else Hold(m, "torque", 0.5, -1, 0.01)) for i, m in margins.items()}
    assert firm_first([1, 5, 2, 6, 3, 4], nodes, 1.0) == [2, 4, 6, 1, 3, 5]
    assert firm_first([1, 5, 2, 6, 3, 4], nodes, -1.0) == [1, 2, 6, 3, 4, 5]


def _plans_found(planner, monkeypatch, n: int):
    """Handover motions as planned for the first `n` grasps that have them, none after:
    returns the receiving nodes asked about, and the call index of each found plan."""
    from regrasp_planner.core.handover_motion import HandoverMotionPlanner
    calls, found = [], []
    orig = HandoverMotionPlanner.plan

    def spy(self, graph, giver, receiver, *a, **k):
        calls.append(receiver.index)
        if len(found) >= n:
            return None
        p = orig(self, graph, giver, receiver, *a, **k)
        if p is not None:
            found.append(len(calls) - 1)
        return p

    monkeypatch.setattr(HandoverMotionPlanner, "plan", spy)
    return calls, found


def test_the_search_stops_after_its_alternative_tries_once_it_has_a_plan(planner, scene, monkeypatch):
    """Past the first plan, `alternative_tries` ranked grasps in a row without motions end
    the search: the rest of the ranking is not worth the executive's wait."""
    cloud, cur = scene
    monkeypatch.setattr(planner.config, "time_budget", 1e9)
    monkeypatch.setattr(planner.config, "alternative_tries", 3)
    calls, found = _plans_found(planner, monkeypatch, 1)
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1)
    assert r.success and len(r.plans) == 1, r.message
    assert len(calls) == found[0] + 1 + 3, (calls, found)
    # Nothing found: every ranked grasp is tried (within the hard stop); one stage here.
    monkeypatch.setattr(planner.config, "firm_hold_margin", -1.0)
    calls, _ = _plans_found(planner, monkeypatch, 0)
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1)
    assert not r.success and "no handover has collision-free" in r.message
    ranked = [n for n in r.graph.nodes if r.graph.edge(0, n.index) is not None]
    assert len(calls) == len(ranked) > 4, (len(calls), len(ranked))


def test_firm_grasps_are_searched_before_any_other_is_assessed(planner, scene, monkeypatch):
    """The grasps below firm_hold_margin come after every firm one in the ranking: their
    handovers are planned only once no firm grasp has motions."""
    from regrasp_planner.core.handover_motion import HandoverMotionPlanner
    cloud, cur = scene
    monkeypatch.setattr(planner.config, "time_budget", 1e9)
    margins = []
    monkeypatch.setattr(HandoverMotionPlanner, "plan",
                        lambda self, graph, giver, receiver, *a, **k: margins.append(receiver.hold.margin))
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1, object_mass=0.25)
    assert not r.success
    firm = planner.config.firm_hold_margin
    n_firm = sum(m >= firm for m in margins)
    assert 0 < n_firm < len(margins), margins            # both stages ran
    assert all(m >= firm for m in margins[:n_firm]) and all(m < firm for m in margins[n_firm:]), margins
    rest = margins[n_firm:]
    assert rest == sorted(rest, reverse=True)             # the others steadiest first


def test_planning_stops_at_its_first_plan_once_the_budget_is_spent(planner, scene, monkeypatch):
    """The executive waits a bounded time for an answer: past the budget the search returns
    the plan it has; without one it goes on to HARD_STOP times the budget."""
    cloud, cur = scene
    monkeypatch.setattr(planner.config, "time_budget", 1e-9)
    monkeypatch.setattr(type(planner), "HARD_STOP", 1e15)     # the hard stop never comes
    calls, found = _plans_found(planner, monkeypatch, 4)
    r = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1)
    assert r.success and len(r.plans) == 1 and len(calls) == found[0] + 1, (r.message, calls, found)
    monkeypatch.setattr(planner.config, "time_budget", 1e9)
    monkeypatch.setattr(planner.config, "alternative_tries", 1000)
    calls, found = _plans_found(planner, monkeypatch, 4)
    full = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1)
    assert full.success and len(full.plans) == len(found) >= 2, full.message


def test_a_measured_weight_refuses_the_grasps_that_would_not_hold(planner, scene):
    """With the object's weight measured, grasps below min_hold_margin are refused and the
    answer says why; the hull's assumed weight only orders them."""
    cloud, cur = scene
    heavy = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1, object_mass=200.0)
    assert not heavy.success and "would hold the measured 200.000 kg" in heavy.message, heavy.message
    assert "hold margin" in heavy.message and "floor" in heavy.message
    light = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1, object_mass=0.05)
    assert light.success and "0.050 kg measured" in light.message, light.message
    # Kept: it holds with the center of mass at its estimate (with the model's spare) and
    # anywhere within its error bound -- or the model cannot score it (ranked last).
    assert all((p.node.hold.nominal >= planner.config.min_hold_margin and p.node.hold.margin >= 0.0)
               or p.node.hold.margin <= -1.0 for p in light.plans)
    assert all(p.node.hold.nominal >= p.node.hold.margin for p in light.plans)
    bad = planner.plan_next_grasp(cloud, cur, [cur], "paper", seed=1, object_mass=float("nan"))
    assert not bad.success and "not a weight" in bad.message


def test_a_failed_motion_search_still_reports_what_is_unseen(planner, scene, monkeypatch):
    """No handover with collision-free motions: the answer is a failure, but the selector's
    estimate of the unseen surface is kept in it (the finish rule asks it then)."""
    cloud, cur = scene
    ok = planner.plan_next_grasp(cloud, cur, [cur], "view_aware", seed=1)
    assert ok.success and 0.0 <= ok.predicted_unseen_fraction <= 1.0, ok.message
    monkeypatch.setattr(planner.handovers, "plan", lambda *a, **k: None)
    r = planner.plan_next_grasp(cloud, cur, [cur], "view_aware", seed=1)
    assert not r.success and "no handover has collision-free approach and retreat motions" in r.message
    assert r.predicted_unseen_fraction == pytest.approx(ok.predicted_unseen_fraction)
