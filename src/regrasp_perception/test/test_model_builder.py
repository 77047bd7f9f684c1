"""The model builder on synthetic captures: bad frames never change the model; a
handover carries the object frame to the other hand; finishing and saving."""
import os

import numpy as np
import pytest

from regrasp_common.core import metrics as ev
from regrasp_common.core.transforms import invert, transform_points
from regrasp_perception.core.model_builder import FrameError, ModelBuilder, PerceptionConfig
from regrasp_perception.synthetic import SyntheticScene, synthetic_handover, view_configurations, wrist_views

CAM = "rgbd_optical_frame"
BIAS = {"arm_left_2_joint": 0.002, "arm_left_4_joint": -0.0015, "arm_right_2_joint": -0.002,
        "arm_right_4_joint": 0.0015, "head_1_joint": 0.001}


def measured(names, q):
    """Encoder readings with a constant bias (kinematics misplaces views by mm)."""
    return np.array([p + BIAS.get(n, 0.0) for n, p in zip(names, q)])


@pytest.fixture(scope="module")
def world(box_scene):
    left, names = box_scene.left, box_scene.names
    qs = view_configurations(left, 5, seed=0)
    caps = [left.render(names, q, noise_std=0.0007, seed=i) for i, q in enumerate(qs)]
    return dict(urdf=box_scene.urdf, box=box_scene.box, left=left, qs=qs, names=names, caps=caps)


def fresh_builder(world, n_views=3, config=None):
    mb = ModelBuilder(world["urdf"], config)
    mb.reset("left", np.eye(4))
    for i, cap in enumerate(world["caps"][:n_views]):
        r = mb.add_view(cap.points, cap.colors, CAM, world["names"], measured(world["names"], cap.positions))
        assert r.accepted, r.message
        if i == 0:
            # The biased first view defines the object frame: the true mesh sits where it put it.
            T_true = invert(world["left"].hand_in_mesh) @ invert(cap.T_base_object) @ cap.T_base_camera
            mb.test_mesh_in_object = r.camera_in_object @ invert(T_true) @ invert(world["left"].hand_in_mesh)
    return mb


def snapshot(mb):
    return (mb.P.keys.copy(), mb.P_i.keys.copy(), mb.model.points().copy(), mb.model.colors().copy(),
            mb.hand_in_object(), mb.holding_arm)


def same(a, b):
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b))


def test_views_build_an_accurate_model(world):
    mb = fresh_builder(world, 5)
    p, _, _ = mb.model_arrays()
    box = world["box"]
    m = ev.evaluate(p, box.vertices, box.faces, T_object_mesh=mb.test_mesh_in_object)
    assert m.precision > 0.99 and m.accuracy_mm < 1.0, m
    # No robot point made it into the model (it would be far from the true surface).
    from regrasp_common.core.transforms import transform_points
    d = ev.point_to_mesh_distance(p, transform_points(mb.test_mesh_in_object, box.vertices), box.faces)
    assert np.max(d) < 0.006


@pytest.mark.parametrize("corruption", ["shift_5cm", "all_nan", "colorless", "black", "empty",
                                        "wrong_frame", "no_frame", "missing_joints", "nan_joints"])
def test_corrupted_frame_is_rejected_and_model_unchanged(world, corruption):
    mb = fresh_builder(world, 3)
    before = snapshot(mb)
    cap = world["caps"][3]
    pts, cols, frame = cap.points.copy(), cap.colors.copy(), CAM
    names, pos = list(world["names"]), measured(world["names"], cap.positions)
    if corruption == "shift_5cm":
        pts = pts + np.array([0.05, 0.0, 0.0])
    elif corruption == "all_nan":
        pts[:] = np.nan
    elif corruption == "colorless":
        cols = None
    elif corruption == "black":
        cols = np.zeros_like(cols)
    elif corruption == "empty":
        pts, cols = pts[:0], cols[:0]
    elif corruption == "wrong_frame":
        frame = "object"
    elif corruption == "no_frame":
        frame = ""
    elif corruption == "missing_joints":
        keep = [i for i, n in enumerate(names) if not n.startswith("head_")]
        names, pos = [names[i] for i in keep], pos[keep]
    elif corruption == "nan_joints":
        pos = pos.copy()
        pos[0] = np.nan
    r = mb.add_view(pts, cols, frame, names, pos)
    assert not r.accepted
    assert r.message.startswith("view rejected")
    assert same(before, snapshot(mb)), "a rejected view changed the model"
    # The builder still works afterwards.
    good = mb.add_view(cap.points, cap.colors, CAM, world["names"], measured(world["names"], cap.positions))
    assert good.accepted, good.message



def test_each_stage_of_a_view_keeps_its_contract(world):
    """One captured view through add_view's stages one at a time: the crop keeps only
    points within crop_radius of the expected object, one per voxel; the self filter only
    removes points; normals face the camera; registration changes nothing; the merge puts
    the corrected view into P_i and the model. A refusing stage leaves the model as it was."""
    import dataclasses
    import time
    from regrasp_common.core.voxel_map import pack, voxel_coords
    mb = fresh_builder(world, 3)
    cap = world["caps"][3]
    names, pos = world["names"], measured(world["names"], cap.positions)
    cfg = mb.config
    before = snapshot(mb)
    view = mb._validate(cap.points, cap.colors, CAM, names, pos, time.perf_counter())
    center = transform_points(view.T_base_obj, mb.crop_center[None])[0]
    raw = transform_points(view.T_base_sensor, view.points)
    assert np.linalg.norm(raw - center, axis=1).max() > cfg.crop_radius      # something to crop
    mb._crop(view)
    assert 0 < len(view.points) < len(raw)
    assert np.linalg.norm(view.points - center, axis=1).max() <= cfg.crop_radius + 1e-9
    keys = pack(voxel_coords(view.points, cfg.voxel_size))
    assert len(np.unique(keys)) == len(keys)
    cropped = {tuple(p) for p in view.points}
    mb._filter_robot(view)
    assert 0 < len(view.points) < len(cropped)                     # the holding fingers go
    assert all(tuple(p) in cropped for p in view.points)
    mb._remove_outliers(view)
    assert view.n_view == len(view.cloud.points) >= cfg.min_view_points
    mb._estimate_normals(view)
    np.testing.assert_allclose(np.linalg.norm(view.vn, axis=1), 1.0, atol=1e-6)
    camera = transform_points(view.T_obj_base @ view.T_base_sensor, np.zeros((1, 3)))[0]
    assert np.all(np.einsum("ij,ij->i", view.vn, camera - view.vp) >= 0)
    reg = mb._register(view)
    assert reg.accepted and reg.method == "colored_icp", reg.message
    assert same(before, snapshot(mb)), "a stage before the merge changed the model"
    r = mb._accept(view, reg)
    assert r.accepted and len(mb.model) >= len(before[2])
    moved = transform_points(reg.transformation, view.vp)
    assert np.all(np.isin(pack(voxel_coords(moved, cfg.voxel_size)), mb.model.keys))
    assert np.all(np.isin(pack(voxel_coords(moved, cfg.voxel_size)), mb.P_i.keys))
    # The outlier stage refuses a view with too few points left: nothing changes.
    after = snapshot(mb)
    mb.config = dataclasses.replace(cfg, min_view_points=10 ** 6)
    refused = mb.add_view(cap.points, cap.colors, CAM, names, pos)
    mb.config = cfg
    assert not refused.accepted and "object points left" in refused.message, refused.message
    assert same(after, snapshot(mb))
    # The first view has nothing to register against.
    first = ModelBuilder(world["urdf"])
    first.reset("left", np.eye(4))
    view = first._validate(cap.points, cap.colors, CAM, names, pos, time.perf_counter())
    for stage in (first._crop, first._filter_robot, first._remove_outliers, first._estimate_normals):
        stage(view)
    assert first._register(view) is None and view.timings["registration"] == 0.0

def test_handover_carries_the_object_frame(world):
    left, names = world["left"], world["names"]
    mb = fresh_builder(world, 5)
    finish = mb.check_finish(0.1)
    assert not finish.finished and finish.update_ratio == 1.0      # first grasp: all new
    # Handover at the last view posture: the right hand takes the object from the other side.
    q_h, right = synthetic_handover(left, names, world["qs"][-1])
    with pytest.raises(FrameError):
        mb.commit_grasp(names, measured(names, q_h), "left")     # already holds it
    n_before = len(mb.model)
    msg = mb.commit_grasp(names, measured(names, q_h), "right")
    assert "right hand holds" in msg and mb.holding_arm == "right"
    assert len(mb.P) == n_before and len(mb.P_i) == 0
    assert mb.handover_unverified      # the handover pose is unconfirmed: wide bounds next
    used = []
    for i, q in enumerate(wrist_views(right, names, q_h, 3, seed=1)):
        cap = right.render(names, q, noise_std=0.0007, seed=10 + i)
        r = mb.add_view(cap.points, cap.colors, CAM, names, measured(names, cap.positions))
        assert r.accepted, r.message
        used.append(r.registration)
    # The first view after the handover mostly shows new surface (kept at its kinematic
    # pose); the next ones overlap it and are registered.
    assert used[1:] == ["colored_icp", "colored_icp"], used
    assert not mb.handover_unverified  # a registered view confirmed (and corrected) it
    p, _, _ = mb.model_arrays()
    m = ev.evaluate(p, world["box"].vertices, world["box"].faces, T_object_mesh=mb.test_mesh_in_object)
    assert m.precision > 0.99 and m.accuracy_mm < 1.0, m
    f = mb.check_finish(0.5)
    assert 0.0 <= f.update_ratio < 1.0 and f.model_voxels == len(mb.model)


def test_save_cloud_and_mesh(world, tmp_path):
    import open3d as o3d
    mb = fresh_builder(world, 3)
    cloud, mesh, n = mb.save(str(tmp_path / "model.ply"), with_mesh=True)
    assert n == len(mb.model) and os.path.isfile(cloud) and mesh.endswith("model_mesh.ply")
    pc = o3d.io.read_point_cloud(cloud)
    assert len(pc.points) == n and pc.has_colors()
    tm = o3d.io.read_triangle_mesh(mesh)
    assert len(tm.triangles) > 100


@pytest.mark.parametrize("bad", ["/etc/hostname/model.ply", "", "model.txt", "/"])
def test_unwritable_save_path_fails_clearly(world, tmp_path, bad):
    from regrasp_perception.core.meshing import SaveError
    mb = fresh_builder(world, 1)
    before = snapshot(mb)
    with pytest.raises(SaveError):
        mb.save(bad)
    assert same(before, snapshot(mb))


def test_reset_validates_and_clears(world):
    mb = fresh_builder(world, 2)
    with pytest.raises(FrameError):
        mb.reset("middle")
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(FrameError):
        mb.reset("left", bad)
    assert len(mb.model) > 0        # refused resets leave the model alone
    mb.reset("right")
    assert len(mb.model) == len(mb.P) == len(mb.P_i) == 0 and mb.holding_arm == "right"


def test_views_before_reset_are_refused(world):
    mb = ModelBuilder(world["urdf"])
    cap = world["caps"][0]
    r = mb.add_view(cap.points, cap.colors, CAM, world["names"], cap.positions)
    assert not r.accepted and "not reset" in r.message


def test_config_round_trip():
    cfg = PerceptionConfig()
    cfg.registration.method = "paper_icp"
    back = PerceptionConfig.from_flat(cfg.to_flat())
    assert back == cfg
    with pytest.raises(KeyError):
        PerceptionConfig.from_flat({"voxel_sise": 0.003})


@pytest.mark.parametrize("radius", [0.0, None])
def test_hand_remnants_after_a_handover_stay_out(world, radius):
    """Regression: finger points a few mm off the pads survive the 2 mm contact padding;
    after a handover they were merged ~cm off the object and counted as new surface."""
    left, names = world["left"], world["names"]
    cfg = PerceptionConfig()
    if radius is not None:
        assert cfg.hand_remnant_radius > 0.005
    else:
        radius = cfg.hand_remnant_radius
    cfg.hand_remnant_radius = radius
    mb = ModelBuilder(world["urdf"], cfg)
    mb.reset("left", np.eye(4))
    for cap in world["caps"][:5]:
        assert mb.add_view(cap.points, cap.colors, CAM, names, measured(names, cap.positions)).accepted
    q_h, right = synthetic_handover(left, names, world["qs"][-1])
    mb.commit_grasp(names, measured(names, q_h), "right")
    q = wrist_views(right, names, q_h, 2, seed=1)[1]
    cap = right.render(names, q, noise_std=0.0007, seed=11)
    pos = measured(names, cap.positions)
    # Remnants: 4 mm outside the right fingertips, away from the object.
    p, n = mb.body.surface_samples(names, pos, r"gripper_right_fingertip_\d_link", spacing=0.002)
    rem = p + 0.004 * n
    T_base_obj = mb.frame.object_in_base(mb.frame.configuration(names, pos, ("right",)))
    from regrasp_common.core.transforms import transform_points
    from scipy.spatial import cKDTree
    far = cKDTree(transform_points(T_base_obj, mb.model.points())).query(rem)[0] > 0.02
    rem = rem[far]
    rem = rem[~mb.self_filter.robot_mask(rem, names, pos, "right")]     # what the self filter lets through
    assert len(rem) > 100
    rem = rem[np.linspace(0, len(rem) - 1, min(len(rem), 200)).astype(int)]   # a few % of the view
    T_base_cam = mb.robot.frame_pose(mb.frame.configuration(names, pos, ("right",)), CAM)
    pts = np.vstack([cap.points, transform_points(invert(T_base_cam), rem)])
    cols = np.vstack([cap.colors, np.full((len(rem), 3), 0.3)])
    r = mb.add_view(pts, cols, CAM, names, pos)
    assert r.accepted, r.message
    # Remnant voxels in the model: points within 3 mm of the injected ones (object frame).
    rem_obj = transform_points(invert(mb.frame.object_in_base(mb.frame.configuration(names, pos, ("right",)))), rem)
    d = cKDTree(rem_obj).query(mb.P_i.points())[0]
    n_rem = int(np.sum(d < 0.003))
    if radius == 0.0:
        assert n_rem > 30          # the filter off: the remnants do get in (the test can fail)
    else:
        assert n_rem == 0
        # ... while the object's points of the view are kept.
        assert len(mb.P_i) > 300


def test_an_object_suspected_moved_in_the_hand_is_relocated(world):
    """A handover attempt turned the box 12 deg in the hand (about the jaw axis): the
    usual 8 deg bound refuses the view (a moved object looks like a bad frame); once the
    executive says the object may have moved, the handover bounds apply, the view
    registers, and the hand's pose in the object frame follows the true motion (what the
    planner then plans from)."""
    from regrasp_perception.core.registration import RegistrationParams
    from regrasp_common.core.transforms import from_rotvec_translation, rotation_angle
    left, names = world["left"], world["names"]
    from regrasp_perception.core.self_filter import RobotBody
    c = np.eye(4)                                                  # grasp center, hand frame
    c[:3, 3] = RobotBody(world["urdf"]).grasp_center_in_hand("left")
    jaw = np.array([0.0, 1.0, 0.0])                                # TALOS closes along the hand's y
    turn = c @ from_rotvec_translation(np.radians(-12.0) * jaw, np.zeros(3)) @ invert(c)
    moved_hand_in_mesh = invert(turn @ invert(left.hand_in_mesh))   # the mesh turned in the hand (turn: hand frame)
    box = world["box"]
    moved = SyntheticScene(world["urdf"], box.vertices, box.faces, box.vertex_colors, "left",
                           hand_in_mesh=moved_hand_in_mesh)
    cap = moved.render(names, world["qs"][3], noise_std=0.0007, seed=9)
    pos = measured(names, cap.positions)

    def relocation_error(suspect: bool, slip_min_gain: float = 0.0) -> float:
        from regrasp_perception.core.registration import RegistrationParams
        mb = fresh_builder(world, 3, PerceptionConfig(registration=RegistrationParams(slip_min_gain=slip_min_gain)))
        before = mb.hand_in_object()
        if suspect:
            mb.suspect_object_moved()
        r = mb.add_view(cap.points, cap.colors, CAM, names, pos)
        expected = before @ invert(left.hand_in_mesh) @ moved_hand_in_mesh
        err = invert(expected) @ mb.hand_in_object()
        return r, np.degrees(rotation_angle(err)), np.linalg.norm(err[:3, 3]), mb

    # Unwarned and without the slip tier, the usual bounds keep the correction small: the
    # view is merged with the whole turn left over (a wrong pose; measured 12.0 deg off).
    r, deg, _, _ = relocation_error(False)
    assert deg > 5.0, r.message
    r, deg, dist, mb = relocation_error(True)
    assert r.accepted, r.message
    assert deg < 1.5 and dist < 0.004, (deg, dist, r.message)
    # A pushed object may move on (the toy airplane of a benchmark run): the rest of the
    # grasp keeps the handover bounds, and a further 12 deg turn is followed too ...
    assert mb.handover_unverified
    turn2 = c @ from_rotvec_translation(np.radians(-24.0) * jaw, np.zeros(3)) @ invert(c)
    moved2_hand_in_mesh = invert(turn2 @ invert(left.hand_in_mesh))
    moved2 = SyntheticScene(world["urdf"], box.vertices, box.faces, box.vertex_colors, "left",
                            hand_in_mesh=moved2_hand_in_mesh)
    cap2 = moved2.render(names, world["qs"][3], noise_std=0.0007, seed=10)

    def after_second_turn(keeps_bounds: bool) -> float:
        mb = fresh_builder(world, 3, PerceptionConfig(pushed_grasp_keeps_bounds=keeps_bounds))
        before = mb.hand_in_object()
        mb.suspect_object_moved()
        assert mb.add_view(cap.points, cap.colors, CAM, names, pos).accepted
        r2 = mb.add_view(cap2.points, cap2.colors, CAM, names, measured(names, cap2.positions))
        err = invert(before @ invert(left.hand_in_mesh) @ moved2_hand_in_mesh) @ mb.hand_in_object()
        return r2, np.degrees(rotation_angle(err)), mb

    r2, deg2, mb = after_second_turn(True)
    assert r2.accepted and r2.registration == "colored_icp" and deg2 < 1.5, (deg2, r2.message)
    # ... which the usual bounds of a grasp refuse (kinematic pose kept, 12 deg off).
    r2, deg2, mb = after_second_turn(False)
    assert not mb.handover_unverified and deg2 > 5.0, (deg2, r2.message)
    # Unwarned with the slip tier on (off by default), the clear fit past the bounds is
    # taken as a slip -- a turn about the jaw axis: the hand's pose follows it whole.
    r, deg, dist, _ = relocation_error(False, 0.2)
    assert r.accepted and "moved in the hand" in r.message, r.message
    assert deg < 1.5 and dist < 0.004, (deg, dist, r.message)


def test_views_refused_after_a_handover_relocate_the_object_together(world):
    """Regression (bowl, benchmark): the object turned 72 deg in the taking hand and held
    still; every view of the grasp was refused ("object lost"). Three refused views in a
    row are registered together against the model from rotations all over SO(3): the turn
    is found, the hand's pose follows, the set-aside views are merged, and the next views
    register (as after a handover, until the next one). Off (relocate_after_views 0), the
    views stay refused."""
    from regrasp_perception.core.self_filter import RobotBody
    from regrasp_common.core.transforms import from_rotvec_translation, rotation_angle
    left, names, box = world["left"], world["names"], world["box"]
    c = np.eye(4)
    c[:3, 3] = RobotBody(world["urdf"]).grasp_center_in_hand("left")
    turn = c @ from_rotvec_translation([0.0, np.radians(60.0), 0.0], np.zeros(3)) @ invert(c)
    moved_hand_in_mesh = invert(turn @ invert(left.hand_in_mesh))
    moved = SyntheticScene(world["urdf"], box.vertices, box.faces, box.vertex_colors, "left",
                           hand_in_mesh=moved_hand_in_mesh)
    caps = [moved.render(names, world["qs"][k], noise_std=0.0007, seed=20 + k) for k in (3, 4, 0, 1)]
    for after in (0, 3):
        mb = fresh_builder(world, 5, PerceptionConfig(relocate_after_views=after))
        before = mb.hand_in_object()
        mb.suspect_object_moved()
        n_model = len(mb.model)
        results = [mb.add_view(cap.points, cap.colors, CAM, names, measured(names, cap.positions)) for cap in caps]
        err = invert(before @ invert(left.hand_in_mesh) @ moved_hand_in_mesh) @ mb.hand_in_object()
        assert not results[0].accepted and not results[1].accepted
        if after == 0:
            assert not any(r.accepted for r in results) and len(mb.model) == n_model
            assert np.degrees(rotation_angle(err)) > 50.0
        else:
            assert results[2].accepted and results[2].registration == "relocate", results[2].message
            assert "the 3 refused views of this grasp together" in results[2].message
            assert results[3].accepted and results[3].registration == "colored_icp", results[3].message
            assert np.degrees(rotation_angle(err)) < 1.5 and np.linalg.norm(err[:3, 3]) < 0.004, results[2].message
            # The object moved once in this grasp and may again: its views keep the wide bounds.
            assert len(mb.P_i) > 0 and mb.handover_unverified
    # Not found (a fit asked of it that it cannot reach): the views stay set aside and the
    # search is tried again at every third refused view, not at each (each try ~2 s).
    from regrasp_perception.core.registration import RegistrationParams
    mb = fresh_builder(world, 5, PerceptionConfig(registration=RegistrationParams(relocate_min_fitness=0.99)))
    mb.suspect_object_moved()
    tries = []
    relocate = mb.registrar.relocate
    mb.registrar.relocate = lambda *a: tries.append(len(a[0])) or relocate(*a)
    msgs = []
    for cap in caps + caps[:3]:
        r = mb.add_view(cap.points, cap.colors, CAM, names, measured(names, cap.positions))
        assert not r.accepted, r.message
        msgs.append(r.message)
    assert len(tries) == 2
    together = [i + 1 for i, m in enumerate(msgs) if "refused views of this grasp together" in m]
    assert together == [3, 6] and "the 6 refused views of this grasp together" in msgs[5], msgs[5]


def test_within_a_grasp_the_hand_follows_a_fraction_of_each_correction(world):
    """The encoder bias misplaces every view differently (its configuration differs):
    following each correction whole, the hand's pose carries one view's error to the next.
    hand_follow_fraction 0: the hand stays where the reset put it while the views are
    corrected; 1: it moves; 0.5 (the default): in between."""
    from regrasp_common.core.transforms import rotation_angle

    def build(fraction):
        mb = ModelBuilder(world["urdf"], PerceptionConfig(hand_follow_fraction=fraction))
        mb.reset("left", np.eye(4))
        moved = []
        for cap in world["caps"]:
            r = mb.add_view(cap.points, cap.colors, CAM, world["names"], measured(world["names"], cap.positions))
            assert r.accepted, r.message
            moved.append(np.linalg.norm(r.correction[:3, 3]))
        H = mb.hand_in_object()
        # How far the hand's pose moved: meters, plus a millimeter per degree.
        return H, max(moved), np.linalg.norm(H[:3, 3]) + 1e-3 * np.degrees(rotation_angle(H))

    still, largest, _ = build(0.0)
    assert largest > 0.001                      # the views were corrected ...
    assert np.array_equal(still, np.eye(4))     # ... the hand stayed
    _, _, whole = build(1.0)
    _, _, half = build(0.5)
    assert whole > 1e-4 and 0 < half < whole, (half, whole)


def test_a_view_of_new_surface_beside_the_model_keeps_its_kinematic_pose(world):
    """In the first tour a view can show mostly a side no view has shown: it has nothing to
    register against, and refusing it (the old rule, outside the first view after a
    handover) left the toy airplane's first grasp with 5 of 8 views. Kept at its kinematic
    pose it lands on the object; the same view shifted 5 cm (a bad frame) borders nothing
    the model holds and is still refused."""
    from regrasp_sim.core.objects import load_object
    left, names, box = world["left"], world["names"], load_object("box")
    qs = view_configurations(left, 6, seed=0, spread=0.9)
    first, new = (left.render(names, qs[i], noise_std=0.0007, seed=i) for i in (4, 0))

    def builder(flag):
        mb = ModelBuilder(world["urdf"], PerceptionConfig(new_surface_in_any_view=flag))
        mb.reset("left", np.eye(4))
        r = mb.add_view(first.points, first.colors, CAM, names, measured(names, first.positions))
        T_true = invert(left.hand_in_mesh) @ invert(first.T_base_object) @ first.T_base_camera
        return mb, r.camera_in_object @ invert(T_true) @ invert(left.hand_in_mesh)

    old, _ = builder(False)
    r = old.add_view(new.points, new.colors, CAM, names, measured(names, new.positions))
    assert not r.accepted and "disagrees" in r.message, r.message
    mb, mesh_in_object = builder(True)
    before = len(mb.model)
    shifted = mb.add_view(new.points + np.array([0.05, 0.0, 0.0]), new.colors, CAM, names,
                          measured(names, new.positions))
    assert not shifted.accepted and len(mb.model) == before, shifted.message
    r = mb.add_view(new.points, new.colors, CAM, names, measured(names, new.positions))
    assert r.accepted and "kinematic pose kept" in r.message, r.message
    assert len(mb.model) > before + 200
    d = ev.point_to_mesh_distance(mb.model.points(), transform_points(mesh_in_object, box.vertices), box.faces)
    assert np.percentile(d, 95) < 0.005, np.percentile(d, 95)
