"""The development corpus: deterministic, varied, loadable, within the robot's limits."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from regrasp_sim.core import corpus
from regrasp_sim.core.objects import MAX_DIAGONAL, MAX_GRASP_WIDTH, ObjectError, list_objects, load_object


@pytest.fixture(scope="module")
def objects():
    return {name: load_object(name) for name in corpus.corpus_names()}


def test_corpus_is_deterministic_and_objects_are_independent():
    a, b = corpus.corpus_object(5), load_object("corpus:5")
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.vertex_colors, b.vertex_colors)
    assert a.mass == b.mass
    # Another seed gives another object of the same kind.
    c = corpus.corpus_object(5, seed=1)
    assert c.source.endswith(corpus.corpus_kind(5)) and (c.vertices.shape != a.vertices.shape
                                                          or not np.allclose(c.vertices, a.vertices))


def test_at_least_forty_objects_cover_every_kind(objects):
    assert len(objects) >= 40
    kinds = {o.source.split(": ")[1] for o in objects.values()}
    assert kinds == set(corpus.KINDS)
    assert set(corpus.KINDS) >= {"vessel", "mug", "thin_wall", "bottle", "carton", "flat_box", "brick", "fruit",
                                 "tube", "superquadric", "composite", "asymmetric_mass", "open_mesh"}
    # Varied: no two objects share their extents.
    ext = np.round([o.extents * 1000 for o in objects.values()]).astype(int)
    assert len({tuple(e) for e in ext}) == len(ext)


def test_every_object_fits_the_robot_and_spans_the_size_range(objects):
    from regrasp_sim.core.world import MIN_GRASP_WIDTH, TalosWorld
    largest = []
    for name, obj in objects.items():
        obj.check_fits_robot()
        assert obj.diagonal <= MAX_DIAGONAL and MIN_GRASP_WIDTH <= obj.min_width <= MAX_GRASP_WIDTH, name
        assert obj.name == name and obj.faces.max() < len(obj.vertices)
        assert all(np.linalg.matrix_rank(p - p.mean(axis=0), tol=1e-6) == 3 for p in obj.convex_pieces), name
        # The sim finds a grasp for its reset (no physics: the grasp model only).
        TalosWorld.sample_grasp(obj, obj.sample_surface(0.003, seed=0), np.random.default_rng(0))
        largest.append(obj.extents.max())
    assert min(largest) < 0.075 and max(largest) > 0.25            # fruit ... tall bottles
    widths = [o.min_width for o in objects.values()]
    assert min(widths) < 0.025 and max(widths) > 0.9 * MAX_GRASP_WIDTH   # flat boxes ... the gripper's limit


def test_every_object_has_a_color_pattern_with_contrast(objects):
    for name, obj in objects.items():
        quantized = np.round(obj.vertex_colors * 8).astype(int)
        _, counts = np.unique(quantized, axis=0, return_counts=True)
        assert (counts > 0.03 * len(quantized)).sum() >= 2, name
        assert counts.max() < 0.9 * len(quantized), name
        luma = obj.vertex_colors @ np.array([0.299, 0.587, 0.114])
        assert np.ptp(luma) > 0.3, name


def test_mass_is_density_times_volume(objects):
    for name, obj in objects.items():
        assert 0.005 < obj.mass < 1.0, name
        mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=True)
        kind = obj.source.split(": ")[1]
        if kind in ("open_mesh", "asymmetric_mass", "brick"):
            continue
        density = obj.mass / abs(mesh.volume)
        assert 100 < density < 2600, (name, density)   # cardboard packaging .. ceramic
    # Solid shapes' center of mass is the solid's centroid.
    solid = objects["corpus:9"]
    np.testing.assert_allclose(solid.center_of_mass,
                               trimesh.Trimesh(solid.vertices, solid.faces).center_mass, atol=1e-4)


def test_asymmetric_mass_objects_have_an_offset_center_of_mass(objects):
    for name, obj in objects.items():
        if obj.source.endswith("asymmetric_mass"):
            centroid = trimesh.Trimesh(obj.vertices, obj.faces, process=True).center_mass
            assert np.linalg.norm(obj.center_of_mass - centroid) > 0.1 * obj.extents.max(), name


def test_open_meshes_are_open_and_the_others_closed(objects):
    for name, obj in objects.items():
        mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=True)
        is_open = obj.source.endswith("open_mesh")
        assert mesh.is_watertight != is_open, name
        if is_open:   # boundary edges: used by exactly one face
            edges = np.sort(mesh.edges, axis=1)
            _, counts = np.unique(edges, axis=0, return_counts=True)
            assert (counts == 1).sum() >= 12, name


def test_object_spec_expansion():
    assert corpus.expand_object_spec("all") == list_objects()
    assert corpus.expand_object_spec("corpus") == corpus.corpus_names()
    assert corpus.expand_object_spec("corpus:3, mug,corpus:3") == ["corpus:3", "mug"]
    assert corpus.expand_object_spec("all,corpus:0")[-1] == "corpus:0"
    assert corpus.expand_object_spec("meshes/can.ply") == ["meshes/can.ply"]
    with pytest.raises(ObjectError, match="unknown object 'teapot'"):
        corpus.expand_object_spec("mug,teapot")
    with pytest.raises(ObjectError, match=r"corpus:0 \.\. corpus:"):
        corpus.expand_object_spec(f"corpus:{corpus.CORPUS_SIZE}")
    with pytest.raises(ObjectError, match="no objects"):
        corpus.expand_object_spec(" , ")


def test_load_object_names_the_corpus_range():
    with pytest.raises(ObjectError, match="unknown corpus object 'corpus:x'"):
        load_object("corpus:x")
    with pytest.raises(ObjectError, match="corpus:0 .. corpus:"):
        load_object("teapot")


def test_sim_holds_corpus_objects_of_hard_kinds():
    """The sim loads corpus objects by name like built-ins: an open can and a cavity brick."""
    from regrasp_sim.core.world import TalosWorld
    # The first object of each kind (corpus:12 is an open-topped can, corpus:6 a brick).
    names = {}
    for i in range(corpus.CORPUS_SIZE):
        names.setdefault(corpus.corpus_kind(i), f"corpus:{i}")
    world = TalosWorld()
    try:
        for kind in ("open_mesh", "brick"):
            grasp = world.reset(names[kind], "left", seed=0)
            assert 0.0 < grasp.width <= MAX_GRASP_WIDTH, kind
            assert world.obj.name == names[kind]
    finally:
        world.close()
