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
    from regrasp_common.core.robot import talos_urdf
    bottle, can = load_object("bottle"), load_object("can")
    assert bottle.center_of_mass[2] < -0.02 and abs(bottle.center_of_mass[:2]).max() < 1e-3
    np.testing.assert_allclose(can.center_of_mass, 0.0, atol=1e-3)
    import mujoco
    m = compile_model(talos_urdf(), bottle, PhysicsConfig())
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    np.testing.assert_allclose(m.body_ipos[b], bottle.center_of_mass, atol=1e-9)


# -- meshes a user may bring: repaired, or their hull is the solid -------------------------
DENSITY = 400.0   # load_mesh_file's default, kg/m^3


def _open_can(path, r=0.033, h=0.12):
    """A can without its lid: one open surface (side and bottom), not watertight."""
    c = trimesh.creation.cylinder(radius=r, height=h, sections=40)
    top = np.abs(c.face_normals[:, 2] - 1) < 1e-6
    trimesh.Trimesh(c.vertices, c.faces[~top], process=False).export(path)
    return path


def test_open_can_gets_the_mass_and_center_of_its_closed_solid(tmp_path):
    obj = load_object(str(_open_can(tmp_path / "open_can.stl")))
    assert not obj.to_trimesh().is_watertight        # the true surface stays open (evaluation)
    assert "holes closed" in obj.mass_properties and any("open surface" in r for r in obj.repairs)
    # Its top closed: a solid cylinder, centroid at its center (the open surface's own
    # centroid formula puts it 15 mm low), mass from that volume.
    np.testing.assert_allclose(obj.center_of_mass, 0.0, atol=1e-3)
    vol = trimesh.creation.cylinder(radius=0.033, height=0.12, sections=40).volume
    assert obj.mass == pytest.approx(DENSITY * vol, rel=1e-3)


def test_mesh_open_beyond_closing_falls_back_to_its_hull(tmp_path):
    """A hole that is not flat (two adjacent sides of a box missing) gets no lid: the
    convex hull is the solid."""
    a = trimesh.creation.box((0.05, 0.06, 0.1))
    keep = np.ones(len(a.faces), bool)
    keep[:4] = False    # two adjacent sides' triangles missing: one bent hole
    path = tmp_path / "torn.stl"
    trimesh.Trimesh(a.vertices, a.faces[keep], process=False).export(path)
    obj = load_object(str(path))
    assert obj.mass_properties == "convex hull of the open surface"
    # (one corner lost all its faces: the hull of what is left, 5/6 of the box)
    assert obj.mass == pytest.approx(DENSITY * 5 / 6 * 0.05 * 0.06 * 0.1, rel=1e-6)


def test_flipped_normal_box_is_reoriented(tmp_path):
    b = trimesh.creation.box((0.06, 0.1, 0.15))
    faces = b.faces.copy()
    faces[::2] = faces[::2, ::-1]      # every other triangle wound inwards
    path = tmp_path / "flipped_box.ply"
    trimesh.Trimesh(b.vertices, faces, process=False).export(path)
    obj = load_object(str(path))
    assert any("re-oriented" in r for r in obj.repairs)
    tm = obj.to_trimesh()
    assert tm.is_winding_consistent and tm.volume > 0
    # Inconsistent winding halved the volume and moved the centroid 40 mm off before.
    assert obj.mass == pytest.approx(DENSITY * 0.06 * 0.1 * 0.15, rel=1e-6)
    np.testing.assert_allclose(obj.center_of_mass, 0.0, atol=1e-6)


def test_two_loose_parts_keep_their_gap_and_combined_mass(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.08))
    box.apply_translation((0, 0, -0.05))                      # z -0.09 .. -0.01
    ball = trimesh.creation.icosphere(3, 0.03)
    ball.apply_translation((0, 0, 0.04))                      # z 0.01 .. 0.07
    path = tmp_path / "two_parts.stl"
    trimesh.util.concatenate([box, ball]).export(path)
    obj = load_object(str(path))
    assert obj.mass_properties.startswith("2 parts")
    # No collision piece bridges the 20 mm gap between the parts (object frame: bbox
    # center at z = -0.01, so the gap is z in (0, 0.02)).
    for piece in obj.convex_pieces:
        z = piece[:, 2]
        assert z.max() <= 1e-6 or z.min() >= 0.02 - 1e-6, (z.min(), z.max())
    com = (box.volume * -0.05 + ball.volume * 0.04) / (box.volume + ball.volume) - (-0.01)
    np.testing.assert_allclose(obj.center_of_mass, [0, 0, com], atol=1e-4)
    assert obj.mass == pytest.approx(DENSITY * (box.volume + ball.volume), rel=1e-6)


def test_degenerate_and_duplicate_faces_are_removed(tmp_path):
    from regrasp_sim.core.model_builder import palette_groups
    d = trimesh.creation.box((0.05, 0.07, 0.12))
    v = np.vstack([d.vertices, d.vertices[:1]])               # a duplicate vertex
    faces = np.vstack([d.faces, [[0, 1, 1], [2, 2, 2], [0, 8, 0]], d.faces[:3]])
    path = tmp_path / "degenerate.obj"
    trimesh.Trimesh(v, faces, process=False).export(path)
    obj = load_object(str(path))
    tri = obj.vertices[obj.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert len(obj.faces) == 12 and area.min() > 1e-6
    assert obj.to_trimesh().is_watertight and obj.mass == pytest.approx(DENSITY * 0.05 * 0.07 * 0.12)
    # Every visual mesh MuJoCo gets has >= 4 vertices (a lone triangle's color joins another).
    for fidx in palette_groups(obj.vertex_colors, obj.faces).values():
        assert len(np.unique(obj.faces[fidx])) >= 4


def test_a_lone_triangle_of_its_own_color_joins_the_nearest_color():
    from regrasp_sim.core.model_builder import palette_groups
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    v = np.vstack([box.vertices, [[0.1, 0, 0], [0.1, 0.01, 0], [0.1, 0, 0.01]]])
    f = np.vstack([box.faces, [[8, 9, 10]]])
    colors = np.vstack([np.tile([0.2, 0.4, 0.9], (8, 1)), np.tile([0.9, 0.1, 0.1], (3, 1))])
    groups = palette_groups(colors, f)
    assert len(groups) == 1 and sorted(next(iter(groups.values()))) == list(range(len(f)))


# -- refused before anything moves, with the measured reason and the limit ------------------
@pytest.fixture(scope="module")
def limits():
    from regrasp_sim.core.limits import robot_limits
    return robot_limits()


def test_limits_are_measured_on_the_robot_model(limits):
    """From the fingertip collision meshes and the gripper joint of the URDF: the pads open
    about 92 mm; the fingers are about 95 mm broad; the pinch and the mass it holds follow
    from the 1 N*m effort limit."""
    assert 0.085 < limits.max_opening < 0.1 and limits.max_grasp_width <= limits.max_opening
    assert 0.08 < limits.finger_breadth < 0.11
    assert limits.pad_top < limits.contact_depth < limits.pad_tip
    assert 0.0 < limits.tip_past_contact < 0.03
    assert limits.effort == pytest.approx(1.0)
    assert 3.0 < limits.pinch_force < 15.0
    assert limits.max_mass == pytest.approx(2 * limits.friction * limits.pinch_force / 9.81)
    assert limits.two_hand_length == pytest.approx(
        limits.pad_tip - limits.pad_top - limits.palm_clearance + limits.tip_past_contact)


def test_every_builtin_object_is_modelable(limits):
    from regrasp_sim.core.limits import check_object
    for name in list_objects():
        check_object(load_object(name), limits)


def test_too_small_for_two_hands_is_refused_with_the_size_and_the_limit(tmp_path, limits):
    from regrasp_sim.core.limits import check_object
    path = tmp_path / "fruit.stl"
    trimesh.creation.icosphere(4, 0.0225).export(path)     # 45 mm across
    need = round(limits.two_hand_length * 1000)
    with pytest.raises(ObjectError, match=rf"too small for two hands side by side: 45 mm across: a second "
                                          rf"grasp beside this one needs {need} mm"):
        check_object(load_object(str(path)), limits)
    # Just long enough along one axis: modelable.
    ok = tmp_path / "long_fruit.stl"
    trimesh.creation.capsule(height=limits.two_hand_length - 0.045 + 0.005, radius=0.0225).export(ok)
    check_object(load_object(str(ok)), limits)


def test_too_heavy_or_too_slippery_is_refused_with_the_mass_and_the_limit(tmp_path, limits):
    import dataclasses
    from regrasp_sim.core.limits import check_object
    path = tmp_path / "brick.stl"
    trimesh.creation.box((0.2, 0.2, 0.08)).export(path)
    light = load_object(str(path))                         # 1.28 kg of the default density
    heavy = dataclasses.replace(light, mass=1.5 * limits.max_mass)
    with pytest.raises(ObjectError, match=rf"too heavy or too slippery for the grip: "
                                          rf"{heavy.mass:.2f} kg weighs .* holds .* \({limits.max_mass:.2f} kg"):
        check_object(heavy, limits)
    fine = dataclasses.replace(light, mass=0.5 * limits.max_mass)
    check_object(fine, limits)
    slippery = dataclasses.replace(limits, friction=0.2)    # same object, pads that slide
    with pytest.raises(ObjectError, match=r"friction 0.20, .* friction \d\.\d\d would be needed"):
        check_object(fine, slippery)


def test_too_large_for_the_view_or_the_gripper_is_refused_with_the_limit(tmp_path, limits):
    from regrasp_sim.core.limits import check_object
    plank = tmp_path / "plank.stl"
    trimesh.creation.box((0.40, 0.05, 0.05)).export(plank)
    with pytest.raises(ObjectError, match=r"field of view: bounding-box diagonal 0.406 m > 0.310 m"):
        check_object(load_object(str(plank), check=False), limits)
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((0.1, 0.1, 0.1)).export(cube)
    with pytest.raises(ObjectError, match=rf"too big for the gripper: narrowest width 100.0 mm > "
                                          rf"{limits.max_grasp_width * 1000:.1f} mm"):
        check_object(load_object(str(cube), check=False), limits)
