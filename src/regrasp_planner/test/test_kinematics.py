"""IK: random reachable targets (>= 99 % within restarts), limits, view and handover IK."""
import numpy as np
from scipy.spatial.transform import Rotation

from regrasp_planner.core.icosahedron import view_directions


def _random_arm_q(planner, rng, arm):
    q = planner.rest_configuration()
    qi = planner.kin.arm_q[arm]
    q[qi] = rng.uniform(planner.robot.lower[qi], planner.robot.upper[qi])
    return q


def test_hand_ik_reaches_random_reachable_targets(planner):
    rng = np.random.default_rng(7)
    robot, kin = planner.robot, planner.kin
    n, ok = 200, 0
    for i in range(n):
        arm = ("left", "right")[i % 2]
        target = robot.hand_pose(_random_arm_q(planner, rng, arm), arm)   # reachable by construction
        res = kin.hand_ik(arm, target, planner.rest_configuration(), seed=i, restarts=10)
        assert robot.within_limits(res.q)                                    # limits always respected
        if res.success:
            T = robot.hand_pose(res.q, arm)
            assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 2e-3
            assert Rotation.from_matrix(T[:3, :3].T @ target[:3, :3]).magnitude() < 0.02
            ok += 1
    assert ok / n >= 0.99, ok / n


def test_hand_ik_unreachable_target_fails_within_limits(planner):
    target = np.eye(4)
    target[:3, 3] = [2.0, 0.0, 0.0]                                         # 2 m in front
    res = planner.kin.hand_ik("left", target, planner.rest_configuration(), restarts=2)
    assert not res.success and planner.robot.within_limits(res.q)


def test_view_ik_looks_at_the_center_from_the_view_direction(planner):
    g = planner.grippers["left"]
    G = np.eye(4)
    G[:3, 3] = -g.grasp_center_for_width(0.05)        # object frame origin = grasp center
    d = view_directions()
    solved = 0
    for i in range(20):
        res = planner.kin.view_ik("left", G, np.zeros(3), d[i], planner.rest_configuration(), seed=i, restarts=3)
        assert planner.robot.within_limits(res.q)
        if not res.success:
            continue
        solved += 1
        T = planner.kin.camera_in_object(res.q, "left", G)
        p = T[:3, 3]
        assert np.linalg.norm(p) >= 0.5 - 1e-3                              # >= 0.5 m away
        assert np.degrees(np.arccos(p @ d[i] / np.linalg.norm(p))) < 1.0   # on the view direction
        assert T[:3, 2] @ (-p / np.linalg.norm(p)) > np.cos(0.035)          # optical axis to center
    assert solved >= 8          # a grasp in front of the head reaches 12-14 of 20 (docs/architecture.md)


def test_a_failed_start_is_not_solved_again(planner):
    """An attempt from a start that already failed follows the same iterates: it is not run
    again, but its iterations still count, so the answer is the one of running it."""
    from regrasp_common.core.kinematics import Kinematics
    kin = Kinematics(planner.robot)
    evaluated, jacobians = [], kin._jacobians

    def counted(*args):                                   # once per iteration
        evaluated.append(1)
        return jacobians(*args)
    kin._jacobians = counted
    g = planner.grippers["left"]
    G = np.eye(4)
    G[:3, 3] = -g.grasp_center_for_width(0.05)
    q0 = planner.rest_configuration()
    failing = 0
    for i, d in enumerate(view_directions()):
        once = kin.view_ik("left", G, np.zeros(3), d, q0, seed=i, restarts=0)
        evaluated.clear()
        twice = kin.view_ik("left", G, np.zeros(3), d, q0, seed=i, restarts=1, seeds=[q0])
        if once.success:
            assert twice.success and twice.q.tobytes() == once.q.tobytes() and twice.iterations == once.iterations
            continue
        failing += 1
        assert not twice.success and twice.q.tobytes() == once.q.tobytes() and twice.error == once.error
        assert twice.iterations == 2 * once.iterations and twice.restarts == 1
        assert len(evaluated) == once.iterations          # the second attempt was not run
    assert failing >= 3                                   # the fingertip side is out of sight


def test_handover_ik_holds_the_relative_pose(planner):
    rng = np.random.default_rng(3)
    g = planner.grippers["left"]
    ok = 0
    for i in range(20):
        GL = np.eye(4)
        GL[:3, 3] = -g.grasp_center_for_width(0.05) + [0, 0, 0.05]
        GR = np.eye(4)
        GR[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.4).as_matrix() @ \
            Rotation.from_euler("x", np.pi).as_matrix()
        GR[:3, 3] = GR[:3, :3] @ GL[:3, 3]
        res = planner.kin.handover_ik(GL, GR, np.zeros(3), planner.rest_configuration(),
                                      planner.builder.target, seed=i, restarts=4)
        assert planner.robot.within_limits(res.q)
        if res.success:
            ok += 1
            TL, TR = planner.robot.hand_pose(res.q, "left"), planner.robot.hand_pose(res.q, "right")
            E = np.linalg.inv(np.linalg.inv(TL) @ TR) @ (np.linalg.inv(GL) @ GR)
            assert np.linalg.norm(E[:3, 3]) < 2e-3
            assert Rotation.from_matrix(E[:3, :3]).magnitude() < 0.02
            center = TL @ np.linalg.inv(GL) @ [0, 0, 0, 1]
            assert np.linalg.norm(center[:3] - planner.builder.target) < 0.08 + 1e-6
    assert ok >= 18
