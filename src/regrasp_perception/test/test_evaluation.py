"""Coverage, Chamfer-L1 and F-score against hand-computed values on simple shapes."""
import numpy as np
import pytest

from regrasp_perception.core import evaluation as ev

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
