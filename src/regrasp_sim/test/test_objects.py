"""The object library: nine built-ins that suit the robot, user meshes, clear errors."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from regrasp_sim.core.objects import (MAX_DIAGONAL, MAX_GRASP_WIDTH, ObjectError, list_objects, load_object,
                                      minimum_width)


def test_nine_builtin_objects_suit_the_robot():
    names = list_objects()
    assert len(names) == 9 and len(set(names)) == 9
    for name in names:
        obj = load_object(name)
        assert obj.vertices.shape[1] == 3 and obj.faces.shape[1] == 3 and obj.faces.max() < len(obj.vertices)
        assert obj.vertex_colors.shape == obj.vertices.shape
        assert 0.0 <= obj.vertex_colors.min() and obj.vertex_colors.max() <= 1.0
        assert 0.05 < obj.diagonal < MAX_DIAGONAL, name
        assert obj.min_width < MAX_GRASP_WIDTH, name
        assert 0.02 < obj.mass < 1.0, name
        # Color ICP needs color variation: several distinct colors, each on a real share of the surface.
        quantized = np.round(obj.vertex_colors * 8).astype(int)
        _, counts = np.unique(quantized, axis=0, return_counts=True)
        assert (counts > 0.03 * len(quantized)).sum() >= 2, name
        assert len(counts) >= 3, name
        assert all(np.linalg.matrix_rank(p - p.mean(axis=0), tol=1e-6) == 3 for p in obj.convex_pieces), name


def test_objects_are_deterministic_and_centered():
    a, b = load_object("mug"), load_object("mug")
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.vertex_colors, b.vertex_colors)
    center = 0.5 * (a.vertices.min(axis=0) + a.vertices.max(axis=0))
    assert np.linalg.norm(center) < 1e-9


def test_true_mesh_round_trip(tmp_path):
    obj = load_object("banana")
    path = obj.write_mesh(tmp_path / "banana.ply")
    back = load_object(str(path))
    assert back.source == str(path)
    np.testing.assert_allclose(back.extents, obj.extents, atol=1e-6)
    assert np.ptp(back.vertex_colors, axis=0).max() > 0.3     # its own colors survived


def test_user_mesh_gets_a_color_pattern(tmp_path):
    path = tmp_path / "puck.stl"
    trimesh.creation.cylinder(radius=0.035, height=0.05, sections=48).export(path)
    obj = load_object(str(path))
    assert obj.name == "puck" and obj.mass > 0
    assert len(np.unique(np.round(obj.vertex_colors, 3), axis=0)) >= 3
    assert abs(obj.diagonal - np.sqrt(0.07 ** 2 + 0.07 ** 2 + 0.05 ** 2)) < 2e-3


@pytest.mark.parametrize("filename, content, expected", [
    ("missing.stl", None, "does not exist"),
    ("garbage.stl", b"solid nothing here", "unreadable"),
    ("notes.txt", b"x", "unsupported format"),
])
def test_bad_mesh_files_are_named(tmp_path, filename, content, expected):
    path = tmp_path / filename
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ObjectError, match=expected) as err:
        load_object(str(path))
    assert str(path) in str(err.value)


def test_objects_too_big_for_camera_or_gripper(tmp_path):
    long_box = tmp_path / "plank.stl"
    trimesh.creation.box((0.40, 0.05, 0.05)).export(long_box)
    with pytest.raises(ObjectError, match="field of view"):
        load_object(str(long_box))
    wide = tmp_path / "tray.stl"
    trimesh.creation.box((0.12, 0.12, 0.12)).export(wide)
    with pytest.raises(ObjectError, match="too big for the gripper"):
        load_object(str(wide))
    with pytest.raises(ObjectError, match="unknown object 'teapot'"):
        load_object("teapot")


def test_minimum_width_of_a_box():
    box = trimesh.creation.box((0.03, 0.05, 0.07))
    assert abs(minimum_width(box.vertices) - 0.03) < 1e-9


def test_center_of_mass_is_the_solids_centroid():
    """Uniform density: a bottle's center of mass sits below its box center (thin neck), a
    can's at it; the physics model puts the object's mass there."""
    from regrasp_sim.core.model_builder import PhysicsConfig, compile_model
    from regrasp_sim.core.robot_description import talos_urdf
    bottle, can = load_object("bottle"), load_object("can")
    assert bottle.center_of_mass[2] < -0.02 and abs(bottle.center_of_mass[:2]).max() < 1e-3
    np.testing.assert_allclose(can.center_of_mass, 0.0, atol=1e-3)
    import mujoco
    m = compile_model(talos_urdf(), bottle, PhysicsConfig())
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    np.testing.assert_allclose(m.body_ipos[b], bottle.center_of_mass, atol=1e-9)
