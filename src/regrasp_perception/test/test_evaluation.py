"""Coverage, Chamfer-L1 and F-score against hand-computed values on simple shapes."""
import numpy as np
import pytest
from regrasp_common.core import metrics as ev


L = 0.1  # a 10 cm square in z = 0
SQUARE_V = np.array([[0, 0, 0], [L, 0, 0], [L, L, 0], [0, L, 0]], float)
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


def mean_hypot(a, h):
    """Mean of sqrt(u² + h²) for u uniform on [0, a] (closed form)."""
    F = lambda u: 0.5 * u * np.hypot(u, h) + 0.5 * h * h * np.log(u + np.hypot(u, h))
    return (F(a) - F(0.0)) / a


def test_left_half_observed_2mm_above():
    h, tau, step = 0.002, 0.005, 0.0002
    g = np.arange(0, L / 2 + 1e-12, step)
    gy = np.arange(0, L + 1e-12, step)
    X, Y = np.meshgrid(g, gy)
    obs = np.stack([X.ravel(), Y.ravel(), np.full(X.size, h)], axis=1)
    m = ev.evaluate(obs, SQUARE_V, SQUARE_F, tau=tau, spacing=0.001, seed=0)
    # Every observed point is 2 mm from the surface: accuracy 2 mm, precision 1.
    assert m.accuracy_mm == pytest.approx(2.0, abs=1e-3)
    assert m.precision == 1.0
    # A true sample at x is covered when x <= L/2 + sqrt(tau² - h²).
    expected_cov = (L / 2 + np.sqrt(tau ** 2 - h ** 2)) / L
    assert m.coverage == pytest.approx(expected_cov, abs=0.01)
    # Completeness: h over the observed half, mean hypot over the other half.
    expected_comp = 0.5 * h + 0.5 * mean_hypot(L / 2, h)
    assert m.completeness_mm == pytest.approx(expected_comp * 1000, rel=0.02)
    assert m.chamfer_l1_mm == pytest.approx(0.5 * (2.0 + expected_comp * 1000), rel=0.02)
    assert m.f_score == pytest.approx(2 * expected_cov / (1 + expected_cov), abs=0.01)


def test_perfect_and_empty_observations():
    samples = ev.sample_surface(SQUARE_V, SQUARE_F, 0.001, seed=1)
    m = ev.evaluate(samples, SQUARE_V, SQUARE_F, tau=0.005, spacing=0.002)
    assert m.coverage == 1.0 and m.precision == 1.0 and m.f_score == 1.0
    assert m.accuracy_mm < 1e-3
    e = ev.evaluate(np.empty((0, 3)), SQUARE_V, SQUARE_F)
    assert e.coverage == 0.0 and e.f_score == 0.0 and e.chamfer_l1_mm == float("inf")


def test_points_far_away_count_against_precision():
    obs = np.array([[0.05, 0.05, 0.0], [0.05, 0.05, 0.02]])   # on the surface, 2 cm off
    m = ev.evaluate(obs, SQUARE_V, SQUARE_F, tau=0.005)
    assert m.precision == 0.5
    assert m.accuracy_mm == pytest.approx(10.0, abs=1e-3)      # mean of 0 and 20 mm


def test_object_frame_transform_is_applied():
    T = np.eye(4)
    T[:3, 3] = [1.0, 2.0, 3.0]
    samples = ev.sample_surface(SQUARE_V, SQUARE_F, 0.002) + T[:3, 3]
    m = ev.evaluate(samples, SQUARE_V, SQUARE_F, T_object_mesh=T)
    assert m.coverage == 1.0


def test_box_side_lengths_and_surface_rms():
    from regrasp_sim.core.objects import load_object
    box = load_object("box")
    pts = ev.sample_surface(box.vertices, box.faces, 0.002, seed=0)
    sides = ev.box_side_lengths(pts, 0.5 * box.extents)
    np.testing.assert_allclose(sides, box.extents, atol=1e-6)
    assert ev.surface_rms(pts, box.vertices, box.faces) < 1e-6
    # Push every point 1 mm outwards along its face normal: RMS 1 mm, sides +2 mm.
    half = 0.5 * box.extents
    ax = np.argmax(np.abs(pts) / half, axis=1)
    out = pts.copy()
    out[np.arange(len(pts)), ax] += 0.001 * np.sign(pts[np.arange(len(pts)), ax])
    assert ev.surface_rms(out, box.vertices, box.faces) == pytest.approx(0.001, rel=0.02)
    np.testing.assert_allclose(ev.box_side_lengths(out, half), box.extents + 0.002, atol=1e-5)


def _two_boxes(shift_x: float, flip_second: bool = False):
    """A 10 cm cube and a 10 x 6 x 6 cm bar shifted along x, as one mesh of two parts."""
    import trimesh
    a = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    b = trimesh.creation.box(extents=(0.1, 0.06, 0.06))
    fb = np.asarray(b.faces)[:, ::-1] if flip_second else np.asarray(b.faces)
    v = np.vstack([a.vertices, np.asarray(b.vertices) + [shift_x, 0, 0]])
    return v, np.vstack([a.faces, fb + len(a.vertices)])


def test_winding_number_inside_outside_and_overlap():
    v, f = _two_boxes(0.05)
    w = ev.winding_number(np.array([[-0.03, 0, 0], [0.02, 0, 0], [0.08, 0, 0], [0.3, 0, 0]]), v, f)
    assert w == pytest.approx([1.0, 2.0, 1.0, 0.0], abs=1e-9)


@pytest.mark.parametrize("flip", [False, True])
def test_buried_faces_of_overlapping_parts_are_not_surface(flip):
    # Bar half inside the cube: buried are the cube's face x = 0.05 inside the bar (36 cm²),
    # the bar's four sides for x in (0, 0.05) (4 x 30 cm²) and its face x = 0 (36 cm²),
    # of 600 + 312 cm² in all. Orientation of a part must not matter.
    v, f = _two_boxes(0.05, flip)
    pts, idx = ev.sample_surface(v, f, 0.002, seed=0, return_faces=True)
    keep = ev.outer_surface_mask(v, f, pts, idx)
    assert 1 - keep.mean() == pytest.approx(192 / 912, abs=0.01)
    inside_cube = np.all(np.abs(pts) < 0.05 - 1e-6, axis=1)
    inside_bar = (pts[:, 0] > 1e-6) & (pts[:, 0] < 0.1 - 1e-6) & np.all(np.abs(pts[:, 1:]) < 0.03 - 1e-6, axis=1)
    assert not keep[inside_cube | inside_bar].any()
    assert keep[~(inside_cube | inside_bar)].mean() > 0.995   # only samples on the contact rims may go
    # Coverage of a cloud on the whole outer surface is complete.
    outer = ev.sample_surface(v, f, 0.002, seed=1, outer_only=True)
    assert ev.evaluate(outer, v, f, tau=0.005).coverage > 0.995


def test_faces_pressed_together_are_buried_and_single_parts_keep_everything():
    v, f = _two_boxes(0.1)      # the bar's face x = 0.05 flat on the cube's face: 2 x 36 cm² buried
    pts, idx = ev.sample_surface(v, f, 0.002, seed=0, return_faces=True)
    assert 1 - ev.outer_surface_mask(v, f, pts, idx).mean() == pytest.approx(72 / 912, abs=0.006)
    from regrasp_sim.core.objects import load_object
    cup = load_object("cup")     # one part, concave: every sample is surface
    pts, idx = ev.sample_surface(cup.vertices, cup.faces, 0.003, seed=0, return_faces=True)
    assert ev.outer_surface_mask(cup.vertices, cup.faces, pts, idx).all()
