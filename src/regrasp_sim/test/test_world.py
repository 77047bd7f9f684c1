"""The MuJoCo world against the rest of the system's picture of the robot and the object."""
from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from regrasp_common.core import robot as rd
from regrasp_sim.core.objects import ObjectError, list_objects
from regrasp_sim.core.sensors import SensorConfig, corrupt_depth
from regrasp_sim.core.trajectory import TrajectoryError, TrajectoryStatus
from regrasp_sim.core.world import JOINT_NAMES, SimError, TalosWorld

# Small renders keep the suite fast on shared software GL.
SMALL = dict(width=160, height=120)


@pytest.fixture(scope="module")
def world():
    w = TalosWorld(sensors=SensorConfig(width=160, height=120))
    yield w
    w.close()


def _in_camera(world, points_base, camera_pose):
    T = np.linalg.inv(camera_pose)
    return points_base @ T[:3, :3].T + T[:3, 3]


def _object_points_base(world, spacing=0.003):
    T = world.object_pose()
    pts = world.obj.sample_surface(spacing)
    return pts @ T[:3, :3].T + T[:3, 3]


# -- kinematics --------------------------------------------------------------------------
def test_mujoco_and_pinocchio_forward_kinematics_agree(world):
    from regrasp_common.core.robot_model import RobotModel
    model = RobotModel(rd.talos_urdf())
    rng = np.random.default_rng(0)
    frames = [rd.HAND_FRAME["left"], rd.HAND_FRAME["right"], rd.CAMERA_FRAME]
    for _ in range(25):
        q = rng.uniform(world.lower, world.upper)
        pin_q = model.configuration(JOINT_NAMES, q, strict=True)
        for frame in frames:
            T_mj = world.frame_pose(frame, q)
            T_pin = model.frame_pose(pin_q, frame)
            assert np.linalg.norm(T_mj[:3, 3] - T_pin[:3, 3]) < 1e-6, frame
            assert np.abs(T_mj[:3, :3] - T_pin[:3, :3]).max() < 1e-6, frame


def test_camera_optical_frame_convention(world):
    """z forward (away from the head), x right, y down, as REP-103 optical frames."""
    q = np.zeros(len(JOINT_NAMES))
    T = world.frame_pose(rd.CAMERA_FRAME, q)
    np.testing.assert_allclose(T[:3, 2], [1, 0, 0], atol=1e-9)   # looks forward (base x)
    np.testing.assert_allclose(T[:3, 0], [0, -1, 0], atol=1e-9)  # image right = robot's right
    np.testing.assert_allclose(T[:3, 1], [0, 0, -1], atol=1e-9)  # image down = world down


# -- holding -----------------------------------------------------------------------------
def _arm_swing(world, arm):
    names = list(rd.ARM_JOINTS[arm])
    idx = [JOINT_NAMES.index(n) for n in names]
    q0 = world.true_positions()[idx]
    delta = np.array([0.3, -0.25, 0.4, 0.35, 0.6, -0.4, 0.3]) * (1 if arm == "left" else -1)
    pts = [np.clip(q0 + f * delta, world.lower[idx], world.upper[idx]).tolist() for f in (0.5, 1.0, 0.5, 0.0)]
    return names, [0.5, 1.0, 1.5, 2.0], pts


@pytest.mark.parametrize("arm, obj", [("left", "mug"), ("right", "box")])
def test_held_object_does_not_slip_while_the_arm_moves(world, arm, obj):
    world.reset(obj, arm, seed=3)
    hand = rd.HAND_FRAME[arm]
    rel0 = np.linalg.inv(world.frame_pose(hand)) @ world.object_pose()
    names, times, pts = _arm_swing(world, arm)
    start = world.frame_pose(hand)[:3, 3]
    farthest = [0.0]

    def track(_):
        farthest[0] = max(farthest[0], float(np.linalg.norm(world.frame_pose(hand)[:3, 3] - start)))
    f = world.run_trajectory(names, times, pts, abort_on_collision=True, on_step=track)
    assert f.status == TrajectoryStatus.SUCCESSFUL, f.message
    assert f.max_tracking_error < 0.1 and f.tracking_error < 0.02
    # The hand really travelled (out and back), and the object went with it.
    rel = np.linalg.inv(world.frame_pose(hand)) @ world.object_pose()
    slip = np.linalg.norm(rel[:3, 3] - rel0[:3, 3])
    assert slip < 0.002, f"slipped {slip * 1000:.2f} mm"
    assert f.duration == pytest.approx(2.0) and farthest[0] > 0.1, f"the hand moved {farthest[0]:.3f} m"


def test_reset_is_deterministic_and_reports_the_grasp(world):
    g1 = world.reset("can", "left", seed=11)
    p1, q1 = world.object_pose(), world.measured_positions()
    g2 = world.reset("can", "left", seed=11)
    np.testing.assert_allclose(world.object_pose(), p1, atol=1e-12)
    np.testing.assert_allclose(world.measured_positions(), q1, atol=1e-12)
    np.testing.assert_allclose(g1.hand_in_object, g2.hand_in_object, atol=1e-12)
    # The reported grasp is where the hand really is relative to the object.
    T = world.object_pose() @ g2.hand_in_object
    np.testing.assert_allclose(T, world.frame_pose(rd.HAND_FRAME["left"]), atol=1e-9)
    g3 = world.reset("can", "left", seed=12)
    assert not np.allclose(g3.hand_in_object, g1.hand_in_object, atol=1e-3)


def test_reset_with_a_given_grasp(world):
    g = world.reset("box", "right", seed=5)
    given = g.hand_in_object.copy()
    g2 = world.reset("box", "right", hand_in_object=given, seed=99)
    assert np.linalg.norm(g2.hand_in_object[:3, 3] - given[:3, 3]) < 0.005


def test_measured_joints_misplace_the_object_by_a_few_mm(world):
    world.reset("bottle", "left", seed=0)
    hand = rd.HAND_FRAME["left"]
    err = np.linalg.norm(world.frame_pose(hand, world.measured_positions())[:3, 3] - world.frame_pose(hand)[:3, 3])
    assert 0.0005 < err < 0.01
    a, b = world.measured_positions(), world.measured_positions()
    assert 0 < np.abs(a - b).max() < 0.005      # white noise on top of the bias


# -- gripper -----------------------------------------------------------------------------
def test_gripper_on_nothing_and_on_the_object_are_distinguishable(world):
    world.reset("mug", "left", seed=1)
    on_object = world.run_gripper("left", rd.GRIPPER_CLOSED)
    on_nothing = world.run_gripper("right", rd.GRIPPER_CLOSED)
    assert on_object.stalled and not on_nothing.stalled
    assert abs(on_nothing.measured_position - rd.GRIPPER_CLOSED) < 0.05
    assert abs(on_object.measured_position - rd.GRIPPER_CLOSED) > 0.3
    assert world.object_in_hand("left")
    opened = world.run_gripper("right", rd.GRIPPER_OPEN)
    assert not opened.stalled and abs(opened.measured_position - rd.GRIPPER_OPEN) < 0.05
    # Opening the holding hand drops the object.
    world.run_gripper("left", rd.GRIPPER_OPEN)
    z0 = world.object_pose()[2, 3]
    world.step_for(0.3)
    assert world.object_pose()[2, 3] < z0 - 0.1


def test_gripper_rejects_bad_commands(world):
    with pytest.raises(SimError, match="middle"):
        world.command_gripper("middle", -0.5)
    with pytest.raises(SimError, match="outside"):
        world.command_gripper("left", 1.5)
    with pytest.raises(SimError, match="finite"):
        world.command_gripper("left", math.nan)


# -- camera ------------------------------------------------------------------------------
def test_capture_sees_the_object_where_the_camera_model_predicts(world):
    world.reset("box", "left", seed=2)
    cap = world.capture(noise=False, **SMALL)
    true_cam = world.frame_pose(rd.CAMERA_FRAME)
    # Project the true object surface with the camera model and compare with the depth image.
    pc = _in_camera(world, _object_points_base(world), true_cam)
    K = cap.K
    u = np.round(K[0, 0] * pc[:, 0] / pc[:, 2] + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * pc[:, 1] / pc[:, 2] + K[1, 2]).astype(int)
    inside = (u >= 0) & (u < cap.depth.shape[1]) & (v >= 0) & (v < cap.depth.shape[0]) & (pc[:, 2] > 0)
    assert inside.mean() > 0.99    # the whole object is in the field of view
    d = cap.depth[v[inside], u[inside]]
    z = pc[inside, 2]
    seen = np.isfinite(d) & (np.abs(d - z) < 0.004)
    assert seen.mean() > 0.15 and seen.sum() > 500   # the visible side is rendered at the predicted pixels
    # Nothing is rendered behind a surface point that projects there (tolerance: pixel size).
    assert np.percentile((d - z)[np.isfinite(d)], 95) < 0.004
    # The cloud contains the object: many points on its true surface, in the optical frame.
    tree = cKDTree(pc)
    dist, _ = tree.query(cap.points)
    on_object = dist < 0.004
    assert on_object.sum() > 300
    assert np.all(np.isfinite(cap.points)) and cap.points.dtype == np.float32


def test_noisy_capture_with_measured_camera_pose(world):
    world.reset("mug", "right", seed=4)
    clean = world.capture(noise=False, **SMALL)
    cap = world.capture(**SMALL)
    assert np.all(np.isfinite(cap.points)) and len(cap.points) == len(cap.colors)
    # The capture's camera pose comes from the measured joints: close to, not equal to, the truth.
    err = np.linalg.norm(cap.camera_pose[:3, 3] - world.frame_pose(rd.CAMERA_FRAME)[:3, 3])
    assert 0 < err < 0.01
    surface = cKDTree(_object_points_base(world, 0.002))

    def near_object(c):
        pts_base = c.points @ c.camera_pose[:3, :3].T + c.camera_pose[:3, 3]
        return surface.query(pts_base)[0] < 0.012
    near, near_clean = near_object(cap), near_object(clean)
    # Noise and grazing-angle dropouts remove some of the object, not most of it.
    assert 0.4 * near_clean.sum() < near.sum() < near_clean.sum() and near.sum() > 80
    assert cap.colors[near].std(axis=0).max() > 20   # the mug's colors vary
    assert len(cap.joint_names) == len(cap.joint_positions) == 18
    far = world.capture(max_range=0.3, **SMALL)
    assert len(far.points) < len(cap.points) and np.all(far.points[:, 2] <= 0.3 + 1e-6)


@pytest.fixture(scope="module")
def left_gripper(world):
    from regrasp_common.core.gripper import GripperModel
    from regrasp_common.core.robot_model import RobotModel
    return GripperModel(RobotModel(world.urdf), "left")



def test_the_reset_pad_window_lies_inside_the_gripper_models_pads(world, left_gripper):
    """The window a reset grasp holds the object in comes from the planner's gripper model:
    inside its fingertips across the fingers, between the open pads' palm-side end and the
    closed fingertips' far end, its palm keep-out between the pads and the palm. On TALOS it
    is the window the benchmark's reset grasps were sampled with: a change of it changes
    every built-in object's reset grasp."""
    from regrasp_sim.core.world import GRASP_CENTER, PadWindow, pad_window
    w = world.pad_window
    assert pad_window(left_gripper) == w
    assert w == PadWindow(half_x=0.045, z_range=(-0.158, -0.095), palm_z=-0.092, palm_half=0.058)
    opened = left_gripper.fingertip_windows(left_gripper.max_width)
    closed = left_gripper.fingertip_windows(left_gripper.min_width)
    assert 0 < w.half_x < max(max(-f[1], f[2]) for f in opened)
    top, tip = min(f[3] for f in opened), max(f[4] for f in closed)
    assert -tip < w.z_range[0] < GRASP_CENTER[2] < w.z_range[1] < -top
    assert w.z_range[1] < w.palm_z < -top + 0.005
    # The keep-out covers the palm (the hand link's own pieces) across.
    palm = np.vstack([p.vertices for p in left_gripper.pieces() if p.link == left_gripper.hand_frame])
    assert np.abs(palm[:, :2]).max() <= w.palm_half
    # What the static grasp model tests with, by default: the same window.
    inside = np.array([[0.0, 0.0, -0.12], [0.0, 0.0, -0.09], [0.05, 0.0, -0.12]])
    np.testing.assert_array_equal(w.between_pads(inside), [True, False, False])

@pytest.mark.parametrize("name", list_objects())
def test_every_builtin_object_is_held_and_renders_in_color(world, left_gripper, name):
    g = world.reset(name, "left", seed=0)
    assert 0.0 < g.width < 0.085
    # The width reset reports is where the fingers closed: the pads' gap now, and what the
    # URDF's gripper geometry gives for the finger joint (MuJoCo meshes vs Pinocchio + hulls).
    assert g.width == pytest.approx(world.pad_gap("left"), abs=1e-9)
    assert left_gripper.width(world.gripper_position("left")) == pytest.approx(g.width, abs=0.0025), name
    world.step_for(0.2)
    assert world.object_in_hand("left")
    cap = world.capture(noise=False, **SMALL)
    pc = _in_camera(world, _object_points_base(world, 0.003), world.frame_pose(rd.CAMERA_FRAME))
    dist, _ = cKDTree(pc).query(cap.points)
    cols = cap.colors[dist < 0.003].astype(float)
    assert len(cols) > 50, name   # at 160 x 120, the hand hides part of the smaller ones
    distinct = np.unique(np.round(cols / 32), axis=0)
    assert len(distinct) >= 2 and cols.std(axis=0).max() > 15, name


def test_observer_picture_shows_the_held_object_where_its_camera_projects_it(world):
    """The observer's free camera (session reports): the object is in the picture, at the
    pixel the camera's own geometry puts its center, and bad views are refused."""
    world.reset("box", "left", seed=0)
    az, el, dist = 190.0, -20.0, 1.0
    seen = world.render_observer(160, 120, az, el, dist)
    # The same picture with the object's geoms in a group nobody renders: what differs is the object.
    geoms = np.flatnonzero(world.model.geom_bodyid == world.object_body)
    groups = world.model.geom_group[geoms].copy()
    world.model.geom_group[geoms] = 5
    try:
        without = world.render_observer(160, 120, az, el, dist)
    finally:
        world.model.geom_group[geoms] = groups
    changed = np.abs(seen.astype(int) - without.astype(int)).max(axis=2) > 30
    assert 0.002 < changed.mean() < 0.3
    # Where the free camera (aimed at the mean of the head camera, the hands and the object) projects
    # the object's center: the changed pixels' centroid (off the picture's center: the head
    # camera, which centers the object, would not pass).
    aim = np.mean([world.frame_pose(f)[:3, 3] for f in (rd.CAMERA_FRAME, *rd.HAND_FRAME.values())]
                  + [world.object_pose()[:3, 3]], axis=0)
    a, e = math.radians(az), math.radians(el)
    fwd = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    v = world.object_pose()[:3, 3] - (aim - dist * fwd)
    focal = 60.0 / math.tan(math.radians(world.model.vis.global_.fovy) / 2)
    u_px, v_px = 80 + focal * (v @ right) / (v @ fwd), 60 - focal * (v @ up) / (v @ fwd)
    rows, cols = np.nonzero(changed)
    assert abs(cols.mean() - u_px) < 4 and abs(rows.mean() - v_px) < 4 and abs(u_px - 80) > 6
    assert seen[0, 0].tolist() == [235, 235, 235]    # nothing in view there: the background
    with pytest.raises(SimError, match="elevation"):
        world.render_observer(160, 120, az, 90.0, dist)
    with pytest.raises(SimError, match="render size"):
        world.render_observer(4, 120)


def test_user_mesh_file_is_held_and_seen(world, tmp_path):
    path = tmp_path / "rounded_block.obj"
    mesh = trimesh.creation.capsule(height=0.06, radius=0.025, count=[16, 16])
    mesh.export(path)
    g = world.reset(str(path), "right", seed=0)
    assert world.obj.name == "rounded_block" and g.width < 0.085
    cap = world.capture(noise=False, **SMALL)
    pc = _in_camera(world, _object_points_base(world), world.frame_pose(rd.CAMERA_FRAME))
    assert (cKDTree(pc).query(cap.points)[0] < 0.003).sum() > 80


def test_depth_noise_grows_with_distance_and_drops_grazing_pixels():
    cfg = SensorConfig(depth_dropout=0.0)
    K = np.array([[200.0, 0, 79.5], [0, 200.0, 59.5], [0, 0, 1]])
    rng = np.random.default_rng(0)
    stds = []
    for z in (0.5, 1.2):
        depth = np.full((120, 160), z)
        noisy, ok = corrupt_depth(depth, K, cfg, rng, np.ones_like(depth, bool))
        stds.append(np.std(noisy[ok] - z))
    assert stds[1] > 2 * stds[0] > 0
    # A plane seen at ~85 degrees from its normal is lost.
    u = (np.arange(160) - 79.5) / 200.0
    depth = np.tile(0.6 / (1 - 11.0 * u), (120, 1))  # plane x-tilted steeply
    valid = depth > 0
    _, ok = corrupt_depth(np.where(valid, depth, 0), K, cfg, rng, valid)
    assert ok[:, 70:90].mean() < 0.2


# -- bad input keeps the previous state --------------------------------------------------
def test_bad_resets_leave_the_world_unchanged(world, tmp_path):
    world.reset("cup", "left", seed=0)
    pose, t = world.object_pose(), world.time
    (tmp_path / "broken.ply").write_bytes(b"ply\nformat nonsense\n")
    big = tmp_path / "big.stl"
    trimesh.creation.box((0.3, 0.2, 0.1)).export(big)
    for bad, err, text in [("/no/such/mesh.stl", ObjectError, "/no/such/mesh.stl"),
                           (str(tmp_path / "broken.ply"), ObjectError, "broken.ply"),
                           (str(big), ObjectError, "too big")]:
        with pytest.raises(err, match=text):
            world.reset(bad, "left")
        assert world.obj.name == "cup"
        np.testing.assert_allclose(world.object_pose(), pose, atol=1e-12)
        assert world.time == t
    with pytest.raises(SimError, match="unknown arm"):
        world.reset("cup", "middle")
    far_grasp = np.eye(4)
    far_grasp[:3, 3] = [0.0, 0.0, 0.5]
    with pytest.raises(SimError, match="infeasible"):
        world.reset("cup", "left", hand_in_object=far_grasp)
    assert world.obj.name == "cup"
    np.testing.assert_allclose(world.object_pose(), pose, atol=1e-12)
    world.step_for(0.2)
    assert world.object_in_hand("left")


def test_bad_trajectories_are_named_and_ignored(world):
    world.reset("box", "left", seed=0)
    q = world.true_positions()
    arm = list(rd.ARM_JOINTS["left"])
    cases = [
        (["arm_left_8_joint"], [1.0], [[0.0]], TrajectoryStatus.INVALID_JOINTS, "arm_left_8_joint"),
        (["gripper_left_joint"], [1.0], [[0.0]], TrajectoryStatus.INVALID_JOINTS, "gripper"),
        (arm, [1.0], [[math.nan] * 7], TrajectoryStatus.INVALID_GOAL, "NaN"),
        (arm, [1.0, 0.5], [[0.0] * 7, [0.0] * 7], TrajectoryStatus.INVALID_GOAL, "increasing"),
        (arm, [1.0], [[0.0] * 6], TrajectoryStatus.INVALID_GOAL, "7 positions"),
        (["arm_left_4_joint"], [1.0], [[1.0]], TrajectoryStatus.INVALID_GOAL, "arm_left_4_joint"),
        ([], [1.0], [[]], TrajectoryStatus.INVALID_JOINTS, "no joint names"),
    ]
    for names, times, pos, status, text in cases:
        with pytest.raises(TrajectoryError, match=text) as err:
            world.start_trajectory(names, times, pos)
        assert err.value.status == status
        assert world.follower is None or world.follower.status != TrajectoryStatus.RUNNING
    np.testing.assert_allclose(world.true_positions(), q, atol=1e-12)


def test_trajectory_aborts_on_collision_with_the_body(world):
    world.reset("box", "left", seed=0)
    arm = list(rd.ARM_JOINTS["left"])
    f = world.run_trajectory(arm, [2.0], [[0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0]], abort_on_collision=True)
    assert f.status == TrajectoryStatus.COLLISION and "leg_left" in f.message
    assert f.end_time - f.start_time < 2.0
    # It can still move away afterwards.
    back = world.presentation_configuration("left")[[JOINT_NAMES.index(n) for n in arm]]
    f2 = world.run_trajectory(arm, [2.0], [back.tolist()], abort_on_collision=False)
    assert f2.status == TrajectoryStatus.SUCCESSFUL


def test_reset_preempts_a_running_trajectory_and_keeps_time_monotonic(world):
    world.reset("box", "left", seed=0)
    arm = list(rd.ARM_JOINTS["left"])
    q = world.true_positions()[[JOINT_NAMES.index(n) for n in arm]]
    f = world.start_trajectory(arm, [3.0], [(q + 0.2).clip(world.lower[:7], world.upper[:7]).tolist()])
    world.step(50)
    t = world.time
    world.reset("can", "right", seed=0)
    assert f.status == TrajectoryStatus.PREEMPTED and "reset" in f.message
    assert world.time > t and not world.busy


def _path_collides(world, names, target, n=25, start=None):
    """Do robot links touch anywhere on the joint-space line from now (or from `start`:
    names -> positions) to target?"""
    import mujoco
    d = mujoco.MjData(world.model)
    d.qpos[:] = world.data.qpos
    for name, v in (start or {}).items():
        d.qpos[world.qadr[name]] = v
    adr = [world.qadr[name] for name in names]
    q0, q1 = d.qpos[adr].copy(), np.asarray(target, float)
    for t in np.linspace(0.0, 1.0, n):
        d.qpos[adr] = q0 + t * (q1 - q0)
        mujoco.mj_forward(world.model, d)
        for c in d.contact[:d.ncon]:
            b1, b2 = world.model.geom_bodyid[c.geom1], world.model.geom_bodyid[c.geom2]
            if world.object_body not in (b1, b2) and c.dist < 0:
                return True
    return False


def _both_hands_on_the_mug(world):
    """Left hand holds the mug; right hand brought to a handover grasp (planner's dual-arm IK)."""
    from regrasp_common.core.kinematics import Kinematics
    from regrasp_common.core.robot_model import RobotModel
    robot = RobotModel(world.urdf)
    ik = Kinematics(robot)
    # The left hand holds the mug where an any-orientation draw puts it (the scenario these
    # handover tests were written for; the reset's own choice weighs the pinch).
    from regrasp_sim.core.objects import load_object
    mug = load_object("mug")
    surface = mug.sample_surface(0.003, seed=0)
    G0, _ = world.sample_grasp(mug, surface, np.random.default_rng(0))
    held = world.reset(mug, "left", hand_in_object=G0, seed=0)
    rng = np.random.default_rng(0)
    left, right = list(rd.ARM_JOINTS["left"]), list(rd.ARM_JOINTS["right"])
    q_now = robot.configuration(JOINT_NAMES, world.true_positions())
    for k in range(30):
        G, _ = world.sample_grasp(world.obj, surface, rng)
        # Opposite sides of the object: approach axes apart, hands >= 10 cm apart.
        if G[:3, 2] @ held.hand_in_object[:3, 2] > -0.2 or np.linalg.norm(G[:3, 3] - held.hand_in_object[:3, 3]) < 0.1:
            continue
        handover = ik.handover_ik(held.hand_in_object, G, np.zeros(3), q_now, np.array([0.45, 0.0, 0.25]), seed=k)
        if not handover.success:
            continue
        T_r = robot.frame_pose(handover.q, rd.HAND_FRAME["right"])
        pre = T_r.copy()
        pre[:3, 3] += 0.08 * T_r[:3, 2]          # 8 cm back along the approach
        pre_q = ik.hand_ik("right", pre, handover.q, seed=k)
        # The arms get there on a straight line in joint space (one spline segment): the
        # held grasp decides the posture, so some reach through the torso; skip those.
        if not pre_q.success:
            continue
        first = robot.positions(handover.q, left) + robot.positions(pre_q.q, right)
        if not _path_collides(world, left + right, first) and not _path_collides(
                world, right, robot.positions(handover.q, right), start=dict(zip(left + right, first))):
            break
    else:
        pytest.fail("no handover posture found")
    f = world.run_trajectory(left + right, [3.0], [robot.positions(handover.q, left) + robot.positions(pre_q.q, right)])
    assert f.status == TrajectoryStatus.SUCCESSFUL, f.message
    f = world.run_trajectory(right, [1.5], [robot.positions(handover.q, right)])
    assert f.status == TrajectoryStatus.SUCCESSFUL, f.message


def test_handover_from_left_to_right_hand(world):
    """Both hands on the object, then the giver opens: the taker holds it and the object
    barely moves.  The physics a re-grasp relies on."""
    _both_hands_on_the_mug(world)
    p0 = world.object_pose()[:3, 3]
    assert world.run_gripper("right", rd.GRIPPER_CLOSED).stalled
    assert world.object_in_hand("left") and world.object_in_hand("right")
    world.run_gripper("left", rd.GRIPPER_OPEN)
    world.step_for(0.5)
    assert world.object_in_hand("right") and not world.object_in_hand("left")
    assert np.linalg.norm(world.object_pose()[:3, 3] - p0) < 0.005


def test_injected_grasp_failure_closes_on_nothing_and_heals_on_open(world):
    """With failure injection the taker's fingers slide off: they end near fully closed
    (what the executive detects); after opening, the next closing holds again."""
    world.set_grasp_failure(1.0, seed=0)
    try:
        _both_hands_on_the_mug(world)
        failed = world.run_gripper("right", rd.GRIPPER_CLOSED)
        assert not failed.stalled and abs(failed.measured_position - rd.GRIPPER_CLOSED) < 0.05
        assert world.object_in_hand("left") and not world.object_in_hand("right")
        assert world.injected_grasp_failures == 1
        world.run_gripper("right", rd.GRIPPER_OPEN)
        world.set_grasp_failure(0.0)
        held = world.run_gripper("right", rd.GRIPPER_CLOSED)
        assert held.stalled and world.object_in_hand("right")
    finally:
        world.set_grasp_failure(0.0)
    with pytest.raises(SimError):
        world.set_grasp_failure(1.5)


def test_retightening_a_held_grasp_never_fails(world):
    """Injection models closing onto the object; a hand that already holds it and is
    commanded closed again (hold checks, the two-step release) keeps its grip."""
    _both_hands_on_the_mug(world)
    assert world.run_gripper("right", rd.GRIPPER_CLOSED).stalled
    before = world.injected_grasp_failures
    world.set_grasp_failure(1.0, seed=0)
    try:
        again = world.run_gripper("right", rd.GRIPPER_CLOSED)
        assert again.stalled and world.object_in_hand("right") and world.injected_grasp_failures == before
        # Not even when only one side's pads touch (a grip on a finger link): the taker
        # closed since it last opened, so this is no new grasp. Nor the giver, whose grasp
        # is the reset's.
        touching = world.object_in_hand
        world.object_in_hand = lambda arm: arm == "left"
        try:
            assert world.run_gripper("right", rd.GRIPPER_CLOSED).stalled
            world.object_in_hand = lambda arm: arm == "right"
            assert world.run_gripper("left", rd.GRIPPER_CLOSED).stalled
        finally:
            world.object_in_hand = touching
        assert world.injected_grasp_failures == before
        assert world.object_in_hand("left") and world.object_in_hand("right")
    finally:
        world.set_grasp_failure(0.0)


def test_hold_test_turns_gravity_through_the_hand(world):
    """Bowl seed 0's first sampled grasp survives the arm swing but pivots 44 deg in the hand
    at the fourth view of a tour: the gravity sweep (weight from every side) finds it, and
    reset draws another grasp."""
    from regrasp_sim.core.objects import load_object
    bowl = load_object("bowl")
    surface, rng = bowl.sample_surface(0.003, seed=0), np.random.default_rng(0)
    world.hold_sweep = False
    try:
        for _ in range(10):    # reset's seeded sequence: the first grasp that settles and swings
            G, _ = TalosWorld.sample_grasp(bowl, surface, rng)
            try:
                world.reset(bowl, "left", hand_in_object=G, seed=0)
            except SimError:
                continue
            if world._hold_test("left")[0]:
                break
    finally:
        world.hold_sweep = True
    ok, why = world._hold_test("left")
    assert not ok and "hold test" in why
    g = world.reset("bowl", "left", seed=0)
    assert not np.allclose(g.hand_in_object, G, atol=1e-3)
    assert world._hold_test("left")[0]


# -- any graspable mesh: a reset grasp that holds, a width that is real -------------------
def _flat_box_surface(size=(0.15, 0.10, 0.03)):
    return trimesh.creation.box(size)


def test_hold_margin_weighs_the_pinch_against_weight_and_lever():
    """The physics of the reset's choice: a pinch across a flat box's thin side, centered on
    its center of mass, is limited by sliding (2 mu F over the weight); the same pinch 70 mm
    off the center turns the box about the contact line first, and three times the mass
    makes it let go there while the centered grasp still holds."""
    surface = trimesh.sample.sample_surface_even(_flat_box_surface(), 6000, seed=0)[0]
    com = np.zeros(3)
    face = np.eye(4)
    face[:3, :3] = np.column_stack([[1, 0, 0], [0, 0, 1], [0, -1, 0]])   # close along the box's z (30 mm)
    face[:3, 3] = face[:3, :3] @ np.array([0.0, 0.0, 0.125])              # grasp center on the box center
    grip = (6.0, 1.0, 0.01)
    m_face = TalosWorld.hold_margin(surface, face, com, 0.2, *grip)
    assert m_face == pytest.approx(2 * 1.0 * 6.0 / (0.2 * 9.81))
    off = face.copy()
    off[:3, 3] += np.array([0.07, 0.0, 0.0])                               # pads near one end
    m_off = TalosWorld.hold_margin(surface, off, com, 0.2, *grip)
    assert m_off < m_face / 2
    assert TalosWorld.hold_margin(surface, off, com, 0.6, *grip) == pytest.approx(m_off / 3, rel=1e-6)
    assert TalosWorld.hold_margin(surface, face, com, 0.6, *grip) > 1.0 > m_off / 3


def test_flat_box_is_held_across_its_thin_side(world, tmp_path):
    """A flat box 30 mm thick: the reset pinches it flat across its thin side (pads on its
    two large faces), and the hold was checked before reset reports it."""
    path = tmp_path / "flat_box.stl"
    _flat_box_surface().export(path)
    for seed in (0, 1):
        g = world.reset(str(path), "left", seed=seed)
        assert g.width == pytest.approx(0.03, abs=0.0015), seed
        closing = g.hand_in_object[:3, 1]            # the hand's closing axis in the object frame
        assert abs(closing[2]) > math.cos(math.radians(3)), (seed, closing)
        world.step_for(0.3)
        assert world.object_in_hand("left")


def test_open_can_is_held_at_a_real_width(world, tmp_path):
    """An open-topped can (not watertight): the collision shape is its closed hull, the
    width reset reports is the can's, never a negative or wider-than-the-gripper one."""
    c = trimesh.creation.cylinder(radius=0.033, height=0.12, sections=40)
    top = np.abs(c.face_normals[:, 2] - 1) < 1e-6
    path = tmp_path / "open_can.stl"
    trimesh.Trimesh(c.vertices, c.faces[~top], process=False).export(path)
    g = world.reset(str(path), "left", seed=0)
    assert 0.0 < g.width <= world.limits.max_opening
    # Across the can's body (at most its 66 mm diameter; a chord where the draw held it
    # off-center), not pinching the rim's zero-thickness sheet.
    assert 0.03 < g.width < 0.068


def test_pad_gap_of_fingers_closed_on_nothing_is_negative(world):
    """The single finger passes between the pair: closed on nothing, the pads are past each
    other. pad_gap says so (it reported +5 mm before: sides were split by position)."""
    world.reset("box", "left", seed=0)
    world.run_gripper("right", rd.GRIPPER_CLOSED)
    assert world.pad_gap("right") < -0.01
    world.run_gripper("right", rd.GRIPPER_OPEN)
    assert world.pad_gap("right") == pytest.approx(world.limits.max_opening, abs=1e-3)


def test_reset_refuses_an_object_too_small_for_two_hands(world, tmp_path):
    path = tmp_path / "fruit.stl"
    trimesh.creation.icosphere(4, 0.0225).export(path)
    with pytest.raises(ObjectError, match="too small for two hands side by side: 45 mm across"):
        world.reset(str(path), "left", seed=0)
    assert world.obj is not None and world.object_in_hand(world.grasp.arm)   # the world is unchanged


# -- wrist force/torque sensors ------------------------------------------------------------
def _weigh(world, scale, samples):
    """Mean held mass per arm over `samples` physics steps, noise-free and noisy, from the
    measured joints (as the planner would weigh it: regrasp_common.core.wrist_load)."""
    exact, noisy = {arm: [] for arm in rd.ARMS}, {arm: [] for arm in rd.ARMS}
    for _ in range(samples):
        world.step(1)
        names, q, _, _ = world.measured_joint_state()
        for out, wrenches in ((exact, world.wrist_wrenches(noise=False)), (noisy, world.wrist_wrenches())):
            for arm, (f, t) in wrenches.items():
                out[arm].append(scale.load(arm, names, q, f, t).mass)
    return {arm: float(np.mean(v)) for arm, v in exact.items()}, {arm: float(np.mean(v)) for arm, v in noisy.items()}


def test_wrist_sensors_weigh_the_held_object_at_two_postures(world):
    """A corpus object in the left hand weighs its mass at the wrist, the empty right hand
    nothing, at the reset posture and after both arms turn the wrists elsewhere. Noise-free,
    15 corpus objects x 2 arms x 2 postures were within 0.1 g: 1 g allowed; noisy (0.3 N per
    axis) the mean of 50 samples has a standard deviation of 4.3 g: 20 g allowed."""
    import mujoco

    from regrasp_common.core.robot_model import RobotModel
    from regrasp_common.core.transforms import angle_between
    from regrasp_common.core.wrist_load import WristLoadModel
    from regrasp_sim.core.corpus import corpus_object

    obj = corpus_object(0)
    world.reset(obj, "left", seed=1)
    scale = WristLoadModel(RobotModel(world.urdf), gravity=world.model.opt.gravity)
    for arm in rd.ARMS:   # the sim's hand is the URDF's
        body = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_BODY, rd.WRIST_FT_FRAME[arm])
        assert scale.hand_mass[arm] == pytest.approx(world.model.body_subtreemass[body], abs=1e-9)
    sensors = [world.frame_pose(rd.WRIST_FT_FRAME[arm]) for arm in rd.ARMS]
    for posture in range(2):
        if posture:
            names = list(rd.ARM_JOINTS["left"] + rd.ARM_JOINTS["right"])
            idx = [JOINT_NAMES.index(n) for n in names]
            delta = np.array([0.3, 0.2, 0.5, 0.3, 0.8, 0.4, 1.0])
            q1 = np.clip(world.true_positions()[idx] + np.concatenate([delta, -delta]),
                         world.lower[idx], world.upper[idx])
            f = world.run_trajectory(names, [1.5], [q1.tolist()])
            assert f.status == TrajectoryStatus.SUCCESSFUL, f.message
            for arm, before in zip(rd.ARMS, sensors):   # the sensors really turned
                assert math.degrees(angle_between(before, world.frame_pose(rd.WRIST_FT_FRAME[arm]))) > 40, arm
        world.step_for(0.3)   # the arm still
        assert world.object_in_hand("left")
        exact, noisy = _weigh(world, scale, 50)
        assert exact["left"] == pytest.approx(obj.mass, abs=1e-3), posture
        assert exact["right"] == pytest.approx(0.0, abs=1e-3), posture
        assert noisy["left"] == pytest.approx(obj.mass, abs=0.02), posture
        assert noisy["right"] == pytest.approx(0.0, abs=0.02), posture


def test_wrist_force_points_up_and_its_noise_leaves_the_other_sensors_alone(world):
    """Still, the wrist force (sensor frame, turned into the world) is the support of what hangs
    below the sensor link: up. Its noise has an RNG of its own: reading the wrists draws
    nothing from the encoders' or the images' streams."""
    from regrasp_sim.core.corpus import corpus_object
    world.reset(corpus_object(0), "right", seed=1)
    world.step_for(0.2)
    enc, img = world.encoders.rng.bit_generator.state, world.image_rng.bit_generator.state
    for arm, (f, t) in world.wrist_wrenches(noise=False).items():
        up = world.frame_pose(rd.WRIST_FT_FRAME[arm])[:3, :3] @ f
        assert up[2] > 10.0 and np.linalg.norm(up[:2]) < 0.1, (arm, up)
    a = world.wrist_wrenches()
    b = world.wrist_wrenches()
    assert not np.array_equal(a["left"][0], b["left"][0])   # white noise, sample to sample
    assert world.encoders.rng.bit_generator.state == enc and world.image_rng.bit_generator.state == img
