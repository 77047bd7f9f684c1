"""Collision layer: broad phase == brute force; known self-collisions; SRDF; attached object."""
import numpy as np
import pytest

from regrasp_planner.core.collision import CollisionModel, convex


def test_broad_phase_agrees_with_brute_force(planner):
    cm = planner.collision
    rng = np.random.default_rng(11)
    colliding = 0
    for _ in range(60):
        q = rng.uniform(planner.robot.lower, planner.robot.upper)
        fast = cm.self_collisions(q)
        slow = cm.self_collisions_brute_force(q)
        assert fast == slow
        assert cm.in_collision(q) == bool(slow)
        colliding += bool(slow)
    assert 5 < colliding < 60          # both outcomes were exercised


def test_broad_phase_agrees_along_one_arm_motions(planner):
    """Along a motion one arm moves: fcl's answers kept for the pairs that did not move
    since they were asked still give brute force's pairs, first_only its verdict."""
    cm, robot = planner.collision, planner.robot
    rng = np.random.default_rng(12)
    colliding = 0
    for k in range(8):
        q0 = planner.rest_configuration()
        qi = planner.kin.arm_q["left" if k % 2 else "right"]
        q0[qi] = rng.uniform(robot.lower[qi], robot.upper[qi])
        q1 = q0.copy()
        q1[qi] = rng.uniform(robot.lower[qi], robot.upper[qi])
        for s in np.linspace(0.0, 1.0, 12):
            q = q0 + s * (q1 - q0)
            fast = cm.self_collisions(q)
            slow = cm.self_collisions_brute_force(q)
            assert fast == slow
            assert bool(cm.self_collisions(q + 0.0, first_only=True)) == bool(slow)
            colliding += bool(slow)
    assert 5 < colliding < 90          # both outcomes were exercised


def test_known_self_collisions(planner):
    cm, robot = planner.collision, planner.robot
    # Arms hanging straight (neutral): the hands are inside the thighs.
    pairs = cm.self_collisions(robot.neutral())
    assert ("arm_left_7_link", "leg_left_3_link") in pairs
    assert ("arm_right_7_link", "leg_right_3_link") in pairs
    # The rest posture is free.
    assert cm.self_collisions(planner.rest_configuration()) == []
    # Left hand driven into the chest.
    q = planner.rest_configuration()
    target = robot.hand_pose(q, "left")
    target[:3, 3] = robot.frame_pose(q, "torso_2_link")[:3, 3] + [0.05, 0.05, 0.0]
    res = planner.kin.hand_ik("left", target, q, restarts=5)
    assert cm.in_collision(res.q)


def test_srdf_disabled_pairs_are_honored(planner, urdf, srdf):
    bare = CollisionModel(planner.robot, None)
    q = planner.rest_configuration()
    extra = set(bare.self_collisions(q)) - set(planner.collision.self_collisions(q))
    # Without the SRDF, pairs it disables (touching by design) are reported.
    assert extra
    assert all(frozenset(p) in planner.collision.allowed for p in extra)


def test_attached_object_hits_the_robot_not_its_hand(planner):
    cm, robot = planner.collision, planner.robot
    g = planner.grippers["left"]
    q = planner.rest_configuration()
    q[robot.q_index("arm_left_1_joint")] = -0.8           # forearm raised in front of the robot
    assert cm.self_collisions(q) == []
    box = np.array([[x, y, z] for x in (-0.04, 0.04) for y in (-0.03, 0.03) for z in (-0.05, 0.05)])
    box_in_hand = box + g.grasp_center_for_width(0.06)          # held between the pads
    small = cm.attach(g.hand_frame, box_in_hand, g.hand_links)
    assert cm.attached_collisions(q, [small]) == []             # touches only its own hand
    huge = cm.attach(g.hand_frame, box * 8.0 + g.grasp_center_for_width(0.06), g.hand_links)
    hits = {h for _, h in cm.attached_collisions(q, [huge])}
    assert hits and not hits & set(g.hand_links)


def test_attached_box_skips_only_links_it_cannot_touch(planner):
    """The held object's box in the world only skips links fcl calls apart: an object at
    random around one link (the only one it may not touch), the arm anywhere, hits it
    exactly when fcl says so of that link without the box test."""
    import dataclasses
    cm, robot = planner.collision, planner.robot
    g = planner.grippers["left"]
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(150):
        q = rng.uniform(robot.lower, robot.upper)
        i = int(rng.integers(len(cm.links)))
        if cm.links[i] == g.hand_frame:
            continue
        place = np.eye(4)
        place[:3, 3] = cm.link_poses(q)[i][:3, 3] + rng.uniform(-0.12, 0.12, 3)
        pose_in_hand = np.linalg.inv(robot.hand_pose(q, "left")) @ place
        held = cm.attach(g.hand_frame, rng.uniform(-0.04, 0.04, (12, 3)), set(cm.links) - {cm.links[i]},
                         pose_in_hand)
        found = cm.attached_collisions(q, [held])
        assert found == cm.attached_collisions(q, [dataclasses.replace(held, box=None)])
        hits += bool(found)
    assert 15 < hits < 135, hits           # both outcomes exercised


def test_gripper_placements(planner):
    pc = planner.placement
    g = planner.grippers["left"]
    T = np.eye(4)
    assert pc.grippers_collide("left", T, 0.05, "right", T, 0.05)            # same place
    far = np.eye(4)
    far[:3, 3] = [0.0, 0.0, -0.4]
    assert not pc.grippers_collide("left", T, 0.05, "right", far, 0.05)
    # A box between the pads: fingertip contact allowed, palm inside is not.
    c = g.grasp_center_for_width(0.05)
    box = np.array([[x, y, z] for x in (-0.02, 0.02) for y in (-0.025, 0.025) for z in (-0.02, 0.02)]) + c
    assert not pc.gripper_hits_object("left", T, 0.05, convex(box))
    deep = box.copy()
    deep[:, 2] = np.where(deep[:, 2] > c[2], 0.0, deep[:, 2])                   # reaches the palm
    assert pc.gripper_hits_object("left", T, 0.05, convex(deep))


def test_hand_boxes_skip_only_pieces_that_cannot_touch(planner, monkeypatch):
    """Two hands at random placements near each other: the pieces' box test gives fcl's
    answer on every pair (a box holds its piece), with both outcomes exercised."""
    from scipy.spatial.transform import Rotation
    from regrasp_planner.core import collision
    pc = planner.placement
    rng = np.random.default_rng(3)
    poses = []
    for _ in range(150):
        T = np.eye(4)
        T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        T[:3, 3] = rng.uniform(-0.12, 0.12, 3)
        poses.append(T)
    boxed = [pc.grippers_collide("left", np.eye(4), 0.05, "right", T, 0.04) for T in poses]
    # The same for a hand against an object whose extent is given.
    box = rng.uniform(-0.04, 0.04, (30, 3))
    geom, extent = convex(box), collision.Extent(box)
    hits = [pc.gripper_hits_object("left", T, 0.05, geom, extent=extent) for T in poses]
    monkeypatch.setattr(collision, "_BOX_SLACK", np.inf)        # every pair asked of fcl
    brute = [pc.grippers_collide("left", np.eye(4), 0.05, "right", T, 0.04) for T in poses]
    assert boxed == brute
    assert 10 < sum(boxed) < 140, sum(boxed)
    assert hits == [pc.gripper_hits_object("left", T, 0.05, geom) for T in poses]
    assert 10 < sum(hits) < 140, sum(hits)


def test_extent_says_apart_only_of_boxes_fcl_calls_apart():
    """A box the hull's extent puts beyond one of its planes does not touch the hull (so the
    hand pieces it skips would not have collided): random boxes whose corner nearest to the
    hull sits within 2 mm of a plane, at the hull vertex the plane touches."""
    import fcl
    from scipy.spatial.transform import Rotation
    from regrasp_planner.core.collision import _GROW, Extent, _collide, transform
    rng = np.random.default_rng(4)
    pts = rng.normal(0.0, [0.04, 0.03, 0.06], (200, 3))
    extent, body = Extent(pts), fcl.CollisionObject(convex(pts), fcl.Transform())
    apart = touching = 0
    for _ in range(2000):
        d = _GROW[rng.integers(len(_GROW))]
        R = Rotation.random(random_state=rng).as_matrix()
        half = rng.uniform(0.002, 0.02, 3)
        corner = -(half * np.sign(d @ R)) @ R.T              # the box's corner farthest along -d
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, pts[np.argmax(pts @ d)] + rng.uniform(-0.002, 0.002) * d - corner
        said_apart = extent.apart(T, np.zeros((1, 3)), half[None])[0]
        touches = _collide(fcl.CollisionObject(fcl.Box(*(2.0 * half)), transform(T)), body)
        assert not (said_apart and touches)
        apart += said_apart
        touching += touches
    assert apart > 500 and touching > 500, (apart, touching)     # both outcomes exercised


def test_closed_grippers_are_not_self_collisions(planner):
    """Closed on nothing the fingers interleave by design (the sim closes to -0.96 rad after
    an object slipped out): the gripper's own links must not count as colliding, or every
    view of the other hand is rejected. Collisions with other links still count."""
    cm, robot = planner.collision, planner.robot
    q = planner.rest_configuration()
    for arm in ("left", "right"):
        g = planner.grippers[arm]
        for pos in (g.closed_position, -0.8, g.position_for_width(0.0)):
            qq = q.copy()
            qq[robot.q_index(g.joint)] = pos
            assert cm.self_collisions(qq) == [] and cm.self_collisions_brute_force(qq) == [], (arm, pos)
    qn = robot.neutral()
    qn[robot.q_index(planner.grippers["left"].joint)] = planner.grippers["left"].closed_position
    assert ("arm_left_7_link", "leg_left_3_link") in cm.self_collisions(qn)   # hand in the thigh


def test_hands_keep_their_clearance(planner, srdf):
    """Hands closer than the clearance collide; farther apart they do not; the broad phase
    (with the far-apart shortcut) still agrees with brute force."""
    cm, robot = planner.collision, planner.robot
    assert cm.hand_clearance == pytest.approx(0.004)
    bare = CollisionModel(robot, srdf)
    q = planner.rest_configuration()
    gl, gr = planner.grippers["left"], planner.grippers["right"]

    def facing(g, approach):     # hand rotation: fingers along `approach`, closing along z
        A = np.stack([g.approach_axis, g.closing_axis, np.cross(g.approach_axis, g.closing_axis)], 1)
        B = np.stack([approach, [0.0, 0.0, 1.0], np.cross(approach, [0.0, 0.0, 1.0])], 1)
        return B @ A.T
    c = (robot.hand_pose(q, "left")[:3, 3] + robot.hand_pose(q, "right")[:3, 3]) / 2 + [0.1, 0.0, 0.1]
    TL, TR = np.eye(4), np.eye(4)
    TL[:3, :3], TL[:3, 3] = facing(gl, np.array([0.0, -1.0, 0.0])), c + [0.0, 0.153, 0.0]
    TR[:3, :3], TR[:3, 3] = facing(gr, np.array([0.0, 1.0, 0.0])), c - [0.0, 0.153, 0.0]
    q = planner.kin.hand_ik("left", TL, q, restarts=3).q
    q = planner.kin.hand_ik("right", TR, q, restarts=3).q      # fingertips a few mm apart
    assert 0.0 < bare.hand_distance(q) < 0.02
    rng = np.random.default_rng(5)
    ti = planner.kin.arm_q["right"]
    near, clear = 0, 0
    for _ in range(150):
        qq = q.copy()
        qq[ti] += rng.normal(0.0, 0.01, len(ti))
        d = bare.hand_distance(qq)
        hands = [p for p in cm.self_collisions(qq) if {p[0][:12], p[1][:12]} == {"gripper_left", "gripper_righ"}]
        assert cm.self_collisions(qq) == cm.self_collisions_brute_force(qq)
        if d > cm.hand_clearance:
            assert not hands, (d, hands)
            clear += 1
        elif d < 0.8 * cm.hand_clearance:   # the grown hulls are within 0.86 of the clearance
            assert hands, d
            near += 1
    assert near > 10 and clear > 10          # both sides exercised
    far = planner.rest_configuration()
    assert bare.hand_distance(far) > 0.3 and cm.self_collisions(far) == []
