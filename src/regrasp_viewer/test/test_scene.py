"""The live viewer's message -> scene logic, without a browser: the robot's meshes at their
links' poses, the object frame following the holding hand, a view's cloud placed with the
joint state it was captured at, and the planner's / perception's markers as primitives."""
import numpy as np
import pytest

from regrasp_common.core.robot import CAMERA_FRAME, HAND_FRAME
from regrasp_common.core.robot import talos_urdf, with_file_uris
from regrasp_common.core.robot_model import RobotModel
from regrasp_viewer.core.scene import SessionScene


@pytest.fixture(scope="module")
def urdf():
    return with_file_uris(talos_urdf())


@pytest.fixture
def scene(urdf):
    s = SessionScene()
    assert s.set_robot(urdf) == []          # every visual mesh is a local file
    return s


def _q(robot, seed):
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper)


def test_robot_meshes_and_object_frame_follow_the_joint_state(scene, urdf):
    import os
    robot = RobotModel(urdf)
    assert len(scene.visuals) > 40 and all(os.path.isfile(v.path) for v in scene.visuals)
    assert scene.object_pose() is None       # nothing held yet
    H = np.eye(4)
    H[:3, 3] = [0.0, 0.01, -0.12]            # object 12 cm in front of the hand
    scene.set_object_frame(HAND_FRAME["right"], H)
    for seed in (1, 2):
        q = _q(robot, seed)
        scene.set_joint_state(robot.joint_names, q)
        pin_q = robot.configuration(robot.joint_names, q)
        np.testing.assert_allclose(scene.link_poses[HAND_FRAME["right"]], robot.hand_pose(pin_q, "right"), atol=1e-9)
        np.testing.assert_allclose(scene.object_pose(), robot.hand_pose(pin_q, "right") @ H, atol=1e-9)


def test_view_cloud_is_placed_with_its_own_joint_state(scene, urdf):
    robot = RobotModel(urdf)
    q_view, q_now = _q(robot, 3), _q(robot, 4)
    scene.set_joint_state(robot.joint_names, q_now)     # the robot moved on since the capture
    pts = np.array([[0.0, 0.0, 0.6], [0.05, -0.02, 0.7]])
    assert not scene.set_view_cloud(10, CAMERA_FRAME, pts, np.full((2, 3), 200.0))
    assert not scene.set_view_joint_state(11, robot.joint_names, q_view)   # other stamp: not this view
    assert scene.set_view_joint_state(10, robot.joint_names, q_view)
    T = robot.camera_pose(robot.configuration(robot.joint_names, q_view))
    np.testing.assert_allclose(scene.view_cloud[0], pts @ T[:3, :3].T + T[:3, 3], atol=1e-9)
    assert np.allclose(scene.view_cloud[1], 200 / 255)
    with pytest.raises(ValueError, match="not a link"):
        scene.set_view_cloud(12, "no_such_frame", pts, None)
        scene.set_view_joint_state(12, robot.joint_names, q_view)


def test_planner_and_perception_markers_become_primitives(scene, urdf):
    from regrasp_perception import conversions as pconv
    from regrasp_planner import conversions as plconv
    from regrasp_planner.core.icosahedron import view_directions
    from regrasp_planner.core.view_sphere import ViewSolution
    from regrasp_viewer.conversions import markers_to_primitives
    dirs = view_directions()
    center = np.array([0.0, 0.0, -0.1])
    reach = []
    for i in (0, 3, 7):
        T = np.eye(4)
        T[:3, 3] = center + 0.6 * dirs[i]
        reach.append(ViewSolution(i, dirs[i], np.zeros(3), 0.6, T))
    msg = plconv.view_sphere_markers(reach, [1, 2], center, dirs, 0.5)
    draw, deleted = markers_to_primitives(msg, "planner")
    scene.set_markers("planner", draw, deleted)
    ok = scene.primitives[("planner", "view_sphere", 0)]
    bad = scene.primitives[("planner", "view_sphere", 1)]
    assert ok.frame == "object" and ok.kind == "spheres"
    np.testing.assert_allclose(ok.points, [r.camera_in_object[:3, 3] for r in reach], atol=1e-6)
    np.testing.assert_allclose(bad.points, center + 0.5 * dirs[[1, 2]], atol=1e-6)
    assert ok.colors[0, 1] > ok.colors[0, 0] and bad.colors[0, 0] > bad.colors[0, 1]   # green / red

    done = np.array([[0.3, 0.0, 0.4], [0.0, 0.5, 0.1]])
    from builtin_interfaces.msg import Time
    pm = pconv.model_markers("object", Time(), np.zeros(3), 0.15, np.eye(4), "t", done)
    draw, deleted = markers_to_primitives(pm, "perception")
    scene.set_markers("perception", draw, deleted)
    np.testing.assert_allclose(scene.primitives[("perception", "views_done", 3)].points, done, atol=1e-6)
    arrow = scene.primitives[("perception", "holding_hand", 1)]
    assert arrow.kind == "lines" and len(arrow.points) == 2
    # A DELETE removes only that marker.
    from visualization_msgs.msg import Marker, MarkerArray
    gone = MarkerArray(markers=[Marker(ns="view_sphere", id=1, action=Marker.DELETE)])
    scene.set_markers("planner", *markers_to_primitives(gone, "planner"))
    assert ("planner", "view_sphere", 1) not in scene.primitives and ("planner", "view_sphere", 0) in scene.primitives


def test_grasp_markers_sketch_each_candidate_with_its_pads_at_the_contacts(urdf):
    from regrasp_planner import conversions as plconv
    from regrasp_planner.core.graph import Node
    from regrasp_common.core.gripper import gripper_models
    from regrasp_viewer.conversions import markers_to_primitives
    grippers = gripper_models(RobotModel(urdf))
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.2]
    nodes = [Node(0, 1, "left", T, 0.05), Node(1, 2, "right", np.eye(4), 0.03)]
    draw, deleted = markers_to_primitives(plconv.grasp_markers(nodes, nodes[1], grippers), "planner")
    cand = next(p for p in draw if p.key[1] == "candidates")
    chosen = next(p for p in draw if p.key[1] == "handover")
    assert cand.kind == "lines" and len(cand.points) == 16 and not deleted
    # The sketch's fingertips are the pads, `width` apart around the grasp center.
    g = grippers["left"]
    c = g.grasp_center_for_width(0.05) + T[:3, 3]
    np.testing.assert_allclose(np.linalg.norm(cand.points[1] - cand.points[3]), 0.05, atol=1e-9)
    np.testing.assert_allclose(0.5 * (cand.points[1] + cand.points[3]), c, atol=1e-9)
    assert np.allclose(chosen.points, cand.points[8:])          # the chosen one is the right-arm node
    draw, deleted = markers_to_primitives(plconv.grasp_markers(nodes, None, grippers), "planner")
    assert ("planner", "handover", 0) in deleted                # no choice: the old one is removed


def test_display_meshes_keep_the_triangle_budget_and_the_robots_shape(scene, tmp_path):
    """The robot as the browser draws it at the default budget: about that many triangles,
    and every mesh within a few mm of its full-resolution surface both ways (no holes, no
    spikes); an unreadable mesh is reported and the others are still drawn."""
    import dataclasses

    import open3d as o3d
    import trimesh

    from regrasp_viewer.core.scene import display_meshes
    from regrasp_viewer.viewer_node import PARAMS
    budget = PARAMS["robot_max_triangles"][0]
    visuals = scene.visuals + [dataclasses.replace(scene.visuals[0], path=str(tmp_path / "missing.stl"))]
    meshes, errors = display_meshes(visuals, budget)
    assert len(errors) == 1 and "missing.stl" in errors[0]
    assert sorted(i for i, _, _ in meshes) == list(range(len(scene.visuals)))
    full = [trimesh.load(v.path, force="mesh") for v in scene.visuals]
    assert sum(len(m.faces) for m in full) > 3 * budget          # the budget does decimate
    assert sum(len(F) for _, _, F in meshes) <= 1.02 * budget

    def distance(V, F, points):
        s = o3d.t.geometry.RaycastingScene()
        s.add_triangles(o3d.core.Tensor(np.asarray(V, np.float32)), o3d.core.Tensor(np.asarray(F, np.uint32)))
        return s.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()
    for (i, V, F), m in zip(meshes, full):
        V0 = np.asarray(m.vertices) * np.asarray(scene.visuals[i].scale)
        a = trimesh.sample.sample_surface(trimesh.Trimesh(V, F, process=False), 2000, seed=0)[0]
        b = trimesh.sample.sample_surface(trimesh.Trimesh(V0, m.faces, process=False), 2000, seed=0)[0]
        far = max(np.percentile(distance(V0, m.faces, a), 99), np.percentile(distance(V, F, b), 99))
        assert far < 0.008, f"{scene.visuals[i].link}: decimated mesh {1000 * far:.1f} mm off (99th percentile)"
    meshes, _ = display_meshes(scene.visuals[:3], 0)                 # 0: the full meshes
    assert [len(F) for _, _, F in meshes] == [len(m.faces) for m in full[:3]]


def test_decimated_meshes_are_read_back_from_the_cache(scene, tmp_path, monkeypatch):
    """The second start with the same files and budget reads the meshes the first one
    decimated (nothing is decimated again: decimation is made to fail); another budget, or
    a changed file, is decimated anew."""
    import dataclasses
    import os
    import shutil

    import open3d as o3d

    from regrasp_viewer.core import scene as scene_module
    visuals = []
    for k, v in enumerate(scene.visuals[:6]):       # copies: the test touches one of the files
        copy = tmp_path / f"{k}_{os.path.basename(v.path)}"
        shutil.copy(v.path, copy)
        visuals.append(dataclasses.replace(v, path=str(copy)))
    cache = tmp_path / "cache"
    first, errors = scene_module.display_meshes(visuals, 3000, cache)
    assert not errors and len(list(cache.glob("*.npz"))) == 1

    def no_decimation(*a, **k):
        raise AssertionError("decimated again")

    monkeypatch.setattr(o3d.geometry.TriangleMesh, "simplify_quadric_decimation", no_decimation)
    again, _ = scene_module.display_meshes(visuals, 3000, cache)
    assert [i for i, _, _ in again] == [i for i, _, _ in first]
    for (_, V, F), (_, V0, F0) in zip(again, first):
        assert np.array_equal(V, V0) and np.array_equal(F, F0)
    with pytest.raises(AssertionError, match="decimated again"):
        scene_module.display_meshes(visuals, 2000, cache)          # another budget
    st = os.stat(visuals[0].path)
    os.utime(visuals[0].path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    with pytest.raises(AssertionError, match="decimated again"):
        scene_module.display_meshes(visuals, 3000, cache)          # a changed file
