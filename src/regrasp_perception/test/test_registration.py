"""Both ICP variants recover a known transform of a synthetic colored cloud."""
import numpy as np
import pytest

from regrasp_common.core.transforms import from_rotvec_translation, rotation_angle, transform_points
from regrasp_common.core.voxel_map import voxel_downsample
from regrasp_perception.core.registration import DISAGREES, NOT_RELOCATED, Registrar, RegistrationParams


def _object_surface(name):
    """Points, colors and normals sampled densely on a built-in object's true surface."""
    from regrasp_sim.core.objects import load_object
    from regrasp_common.core import metrics as ev
    obj = load_object(name)
    tri = obj.vertices[obj.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    # One sample per 1.2 mm² rounded to the nearest: the scenes below were built on it.
    pts, fi = ev.sample_surface(obj.vertices, obj.faces, seed=0, return_faces=True, count=round(area / 0.0012 ** 2))
    tri = obj.vertices[obj.faces[fi]]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return pts, obj.vertex_colors[obj.faces[fi]].mean(axis=1), nrm


def _side(surface, d):
    """What a view from direction d sees of the surface (faces turned towards it), 3 mm voxels."""
    pts, cols, nrm = surface
    m = nrm @ (np.asarray(d, float) / np.linalg.norm(d)) > 0.2
    return voxel_downsample(pts[m], cols[m], 0.003, nrm[m])


@pytest.fixture(scope="module")
def box_views():
    """Two overlapping views (three faces each) of the sim's checkered box, 3 mm voxels."""
    box = _object_surface("box")
    return _side(box, [1, 0.4, 0.3]), _side(box, [0.7, 0.8, 0.2])


# A kinematic error like the encoder bias makes: ~6 mm and 2.3 deg.
T_ERR = from_rotvec_translation([0.02, -0.015, 0.03], [0.004, -0.003, 0.003])


@pytest.mark.parametrize("method", ["colored_icp", "paper_icp"])
def test_recovers_known_transform(box_views, method):
    (tp, tc, tn), (sp, sc, sn) = box_views
    rng = np.random.default_rng(0)
    src = transform_points(T_ERR, sp + rng.normal(0, 0.0005, sp.shape))
    res = Registrar(RegistrationParams(method=method)).register(src, sc, sn @ T_ERR[:3, :3].T, tp, tc, tn)
    assert res.accepted and res.method == method, res.message
    residual = res.transformation @ T_ERR              # identity when fully recovered
    err = np.linalg.norm(transform_points(residual, sp) - sp, axis=1)
    assert np.sqrt(np.mean(err ** 2)) < 0.0005
    assert np.degrees(rotation_angle(residual)) < 0.2
    # The kinematic start really was off by several millimeters.
    assert np.linalg.norm(transform_points(T_ERR, sp) - sp, axis=1).mean() > 0.004


def test_implausible_correction_is_rejected(box_views):
    """A 5 cm shift is beyond any kinematic error: every method's result is refused."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    shift = from_rotvec_translation([0, 0, 0], [0.05, 0.0, 0.0])
    res = Registrar(RegistrationParams()).register(transform_points(shift, sp), sc, sn, tp, tc, tn)
    assert not res.accepted
    assert [a.method for a in res.attempts] == ["colored_icp", "point_to_plane", "kinematic"]
    assert res.decision == DISAGREES, res.message


def test_unknown_method_is_an_error():
    with pytest.raises(ValueError, match="unknown registration method"):
        Registrar(RegistrationParams(method="magic"))


def test_correction_size_is_measured_at_the_view():
    """A rotation about the view's own center moves the view's points little, however far
    the frame's origin is (the object frame's origin is the first hand, ~16 cm away)."""
    from regrasp_perception.core.registration import centroid_shift
    c = np.array([0.0, 0.0, -0.25])
    C, Ci = np.eye(4), np.eye(4)
    C[:3, 3], Ci[:3, 3] = c, -c
    T = C @ from_rotvec_translation([np.radians(5.0), 0, 0], [0, 0, 0]) @ Ci
    assert np.linalg.norm(T[:3, 3]) > 0.02            # at the origin: looks like 2 cm
    assert centroid_shift(T, c) < 1e-9
    assert abs(centroid_shift(from_rotvec_translation([0, 0, 0], [0.003, 0.004, 0]), c) - 0.005) < 1e-12


def _about(centroid, rotvec, t=(0, 0, 0)):
    C, Ci = np.eye(4), np.eye(4)
    C[:3, 3], Ci[:3, 3] = centroid, -centroid
    return from_rotvec_translation([0, 0, 0], t) @ C @ from_rotvec_translation(rotvec, [0, 0, 0]) @ Ci


def test_rotation_about_a_far_object_is_recovered(box_views):
    """Regression: the box 25 cm from the frame origin, view off by 5 deg about the box
    (the can after a handover): the origin moves 2.2 cm, the view 0 -- must be accepted."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    off = np.array([0.0, 0.0, -0.25])
    tp, sp = tp + off, sp + off
    E = _about(sp.mean(axis=0), [0, np.radians(5.0), 0], [0.002, 0, 0])
    assert np.linalg.norm(E[:3, 3]) > 0.02
    res = Registrar(RegistrationParams()).register(transform_points(E, sp), sc, sn @ E[:3, :3].T, tp, tc, tn)
    assert res.accepted and res.method == "colored_icp", res.message
    residual = res.transformation @ E
    assert np.sqrt(np.mean(np.sum((transform_points(residual, sp) - sp) ** 2, axis=1))) < 0.001


def test_unverified_handover_allows_a_pivot(box_views):
    """Regression: the object pivots ~15 deg in the taking hand when the giver opens. Beyond
    the normal bounds the correction is refused; right after a handover it is recovered."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    E = _about(sp.mean(axis=0), [0, 0, np.radians(14.0)])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    normal = Registrar(RegistrationParams(slip_min_gain=0.0)).register(src, sc, srn, tp, tc, tn)
    assert not (normal.accepted and normal.method != "kinematic") or \
        np.degrees(rotation_angle(normal.transformation)) <= 8.0
    res = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert res.accepted and res.method == "colored_icp" and not res.slip, res.message
    residual = res.transformation @ E
    assert np.sqrt(np.mean(np.sum((transform_points(residual, sp) - sp) ** 2, axis=1))) < 0.001


def test_within_a_grasp_a_clear_fit_past_the_bounds_is_a_slip(box_views):
    """With the slip tier on (slip_min_gain, off by default), within a grasp the same 14 deg
    turn, fitting far better than the kinematic pose, is taken as the object having
    slipped (the hand's pose then follows it whole); one that fits no better than where
    the view was stays refused."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    E = _about(sp.mean(axis=0), [0, 0, np.radians(14.0)])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    res = Registrar(RegistrationParams(slip_min_gain=0.2)).register(src, sc, srn, tp, tc, tn)
    assert res.accepted and res.slip and res.method == "colored_icp", res.message
    residual = res.transformation @ E
    assert np.sqrt(np.mean(np.sum((transform_points(residual, sp) - sp) ** 2, axis=1))) < 0.001
    strict = Registrar(RegistrationParams(slip_min_gain=0.9)).register(src, sc, srn, tp, tc, tn)
    assert not strict.slip and (strict.method == "kinematic" or not strict.accepted)
    assert any(r.criterion == "gain" and r.method == "colored_icp" for r in strict.reasons), strict.message


def test_a_large_turn_after_a_handover_needs_a_clearly_better_fit(box_views):
    """Regression (mug, CI): the object turned 50 deg in the taking hand. Beyond the 40 deg
    handover bound a turn is accepted only when it fits clearly better than the kinematic
    pose (a turn a symmetric object cannot show fits no better, and stays refused)."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    E = _about(sp.mean(axis=0), [np.radians(50.0), 0, 0])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    normal = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn)
    assert not normal.accepted or normal.method == "kinematic", normal.message
    res = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert res.accepted and res.method == "colored_icp", res.message
    assert np.degrees(rotation_angle(res.transformation)) > 45.0
    residual = res.transformation @ E
    assert np.sqrt(np.mean(np.sum((transform_points(residual, sp) - sp) ** 2, axis=1))) < 0.001
    # The same turn, asked to beat the kinematic pose (fitness 0.57 here: flat faces still
    # overlap) by more than it does, is refused and says why.
    strict = Registrar(RegistrationParams(handover_turn_min_gain=0.5)).register(
        src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert strict.method == "kinematic" or not strict.accepted
    assert any(r.criterion == "gain" and r.method == "colored_icp" for r in strict.reasons), strict.message
    # Past the turn tier nothing is accepted, whatever the fit.
    capped = Registrar(RegistrationParams(handover_turn_max_rotation_deg=45.0)).register(
        src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert capped.method == "kinematic" or not capped.accepted
    assert any(r.criterion == "rotation" and r.method == "colored_icp" for r in capped.reasons), capped.message

def test_relocate_finds_a_turn_from_any_start_and_refuses_a_stranger(box_views):
    """The refused views of a grasp, together, against the model: a turn of 130 deg and a
    7 cm shift (no bounded search reaches it) is found from the fixed starts over SO(3); a
    cloud of another shape fits nowhere and is refused."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    E = _about(sp.mean(axis=0), np.radians(130.0) * np.array([0.6, 0.0, 0.8]), [0.05, 0.05, 0.0])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    res = Registrar(RegistrationParams()).relocate(src, sc, srn, tp, tc, tn)
    assert res.accepted and res.method == "relocate", res.message
    residual = res.transformation @ E
    assert np.sqrt(np.mean(np.sum((transform_points(residual, sp) - sp) ** 2, axis=1))) < 0.001
    from regrasp_common.core import metrics as ev
    from regrasp_sim.core.objects import load_object
    mug = load_object("mug")                       # another object's surface, in the box's place
    mp, fi = ev.sample_surface(mug.vertices, mug.faces, 0.0012, seed=0, return_faces=True)
    mp, mc, _ = voxel_downsample(mp - mp.mean(axis=0) + sp.mean(axis=0),
                                 mug.vertex_colors[mug.faces[fi]].mean(axis=1), 0.003)
    from regrasp_perception.core.registration import make_cloud
    mug_cloud = make_cloud(mp)
    mug_cloud.estimate_normals()
    stranger = Registrar(RegistrationParams()).relocate(mp, mc, np.asarray(mug_cloud.normals), tp, tc, tn)
    assert not stranger.accepted and stranger.decision == NOT_RELOCATED, stranger.message
    assert {r.criterion for r in stranger.reasons} & {"fitness", "gain", "rmse"}, stranger.reasons


def test_where_the_object_is_known_to_move_the_kinematic_pose_needs_a_clear_overlap(box_views):
    """A view 14 deg off (past the normal bounds) is kept at its kinematic pose when its
    overlap there (fitness 0.51) passes min_fitness; in a grasp the object already moved
    in (trust_kinematics False) that pose needs the wide bounds' overlap and is refused."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    E = _about(sp.mean(axis=0), [0, 0, np.radians(14.0)])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    trusted = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn)
    assert trusted.accepted and trusted.method == "kinematic", trusted.message
    doubted = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn, trust_kinematics=False)
    assert not doubted.accepted, doubted.message
    # Refused for the overlap at the kinematic pose: enough for min_fitness, short of the
    # wide bounds' handover_min_fitness.
    p = RegistrationParams()
    [kin] = [a for a in doubted.attempts if a.method == "kinematic"]
    assert not kin.accepted and p.min_fitness <= kin.fitness < p.handover_min_fitness, (kin.fitness, kin.reason)
    assert [r.criterion for r in kin.reasons] == ["fitness"], kin.reason


@pytest.fixture(scope="module")
def airplane_views():
    """The sim's toy airplane: a whole model and one side of it (3 mm voxels). Its wings
    and tail give ICP local optima a box does not have."""
    pts, cols, nrm = toy = _object_surface("toy_airplane")
    return voxel_downsample(pts, cols, 0.003, nrm), _side(toy, [0.7, 0.8, 0.2])


def test_after_a_push_a_weak_fit_is_tried_again_from_turned_starts(airplane_views):
    """Regression (toy airplane, benchmark): pushed 20 deg in the hand by a failed handover
    attempt, its first view was placed 13 deg short by ICP from the kinematic pose. A fit
    below handover_restart_below is tried again from turns about the view; the best is kept
    when it fits clearly better (here 0.85 -> 0.99)."""
    (tp, tc, tn), (sp, sc, sn) = airplane_views
    axis = np.array([0.7975, 0.5822, 0.1582])
    E = _about(sp.mean(axis=0), np.radians(20.0) * axis / np.linalg.norm(axis), [-0.0121, 0.0, 0.0066])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T

    def error_mm(res):
        return 1000 * np.sqrt(np.mean(np.sum((transform_points(res.transformation @ E, sp) - sp) ** 2, axis=1)))

    once = Registrar(RegistrationParams(handover_restart_below=0.0)).register(
        src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert once.accepted and error_mm(once) > 3.0, (once.message, error_mm(once))   # stopped short
    again = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert again.accepted and again.method == "colored_icp", again.message
    assert error_mm(again) < 1.0 and again.fitness > once.fitness + 0.1
    # Asked for a larger gain than it brings, the first fit stays.
    strict = Registrar(RegistrationParams(handover_restart_min_gain=0.5)).register(
        src, sc, srn, tp, tc, tn, unverified_handover=True)
    np.testing.assert_allclose(strict.transformation, once.transformation, atol=1e-9)


def test_a_good_fit_or_normal_bounds_are_not_tried_again(airplane_views, monkeypatch):
    """The restarts cost a dozen ICP runs: only a weak fit under the handover bounds pays them."""
    (tp, tc, tn), (sp, sc, sn) = airplane_views
    calls = []
    orig = Registrar.multiscale_icp
    monkeypatch.setattr(Registrar, "multiscale_icp", lambda self, *a, **k: calls.append(1) or orig(self, *a, **k))
    E = _about(sp.mean(axis=0), [0.0, 0.0, np.radians(5.0)])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    res = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert res.accepted and res.fitness >= 0.9 and len(calls) == 1, (res.message, len(calls))
    # A weak fit (the 20 deg push above): under the normal bounds colored ICP and its
    # point-to-plane fallback only; under the handover bounds the restarts too.
    E = _about(sp.mean(axis=0), np.radians(20.0) * np.array([0.7975, 0.5822, 0.1582]), [-0.0121, 0.0, 0.0066])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    calls.clear()
    Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn)
    assert len(calls) <= 2, len(calls)
    calls.clear()
    Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert len(calls) == 1 + 6 * len(RegistrationParams().handover_restart_deg)


def _cylinder_patch(n=4000, seed=0, radius=0.04):
    """Points and outward normals of one side of a cylinder about z (a can's side)."""
    rng = np.random.default_rng(seed)
    phi, z = rng.uniform(-1.0, 1.0, n), rng.uniform(0.0, 0.12, n)
    nrm = np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], axis=1)
    return nrm * radius + np.stack([np.zeros(n), np.zeros(n), z], axis=1), nrm


def test_a_turn_about_a_symmetry_axis_is_not_observable():
    """A can turned about its own axis, or slid along it, looks the same: that part of a
    correction is left out, the observable part (a shift across the axis) kept."""
    from regrasp_perception.core.registration import observable_correction
    p, n = _cylinder_patch()
    turn = from_rotvec_translation([0, 0, np.radians(6)], [0, 0, 0.003])    # about and along the axis
    shift = from_rotvec_translation([0, 0, 0], [0.002, 0.0, 0.0])           # across it
    T2, n_weak = observable_correction(shift @ turn, p, n, 0.01)
    assert n_weak == 2
    assert np.degrees(rotation_angle(T2)) < 0.1
    np.testing.assert_allclose(T2[:3, 3], [0.002, 0.0, 0.0], atol=2e-4)
    # The turn alone is left out entirely; the shift alone is kept.
    T3, _ = observable_correction(turn, p, n, 0.01)     # left with its second-order remainder
    assert np.abs(transform_points(turn, p) - p).max() > 0.004
    assert np.abs(transform_points(T3, p) - p).max() < 0.0003
    T4, _ = observable_correction(shift, p, n, 0.01)
    np.testing.assert_allclose(T4, shift, atol=5e-4)


def test_a_box_corner_observes_every_motion(box_views):
    """Three faces pin every direction: the correction stays as it is; two faces leave the
    slide along their common edge out."""
    from regrasp_perception.core.registration import observable_correction
    (tp, _, tn), (sp, _, sn) = box_views       # three faces, two faces
    T2, n_weak = observable_correction(T_ERR, tp, tn, 0.01)
    assert n_weak == 0
    np.testing.assert_array_equal(T2, T_ERR)
    _, n_weak = observable_correction(T_ERR, sp, sn, 0.01)
    assert n_weak == 1


def test_the_hand_follows_only_the_observed_part_of_a_correction(box_views):
    """The registration result carries the correction the hand's pose follows: all of it
    for a view of three faces, without the slide along their common edge for two."""
    (tp, tc, tn), (sp, sc, sn) = box_views
    rng = np.random.default_rng(0)
    res = Registrar(RegistrationParams()).register(transform_points(T_ERR, sp + rng.normal(0, 0.0005, sp.shape)),
                                                   sc, sn @ T_ERR[:3, :3].T, tp, tc, tn)
    assert res.accepted and res.observed is not None
    # Two faces (x and y): the slide along z, their common edge, is not observed.
    edge = np.array([0.0, 0.0, 1.0])
    c = sp.mean(axis=0)
    moved = lambda T: T[:3, :3] @ c + T[:3, 3] - c
    d_full, d_obs = moved(res.transformation), moved(res.observed)
    np.testing.assert_allclose(d_obs - (d_obs @ edge) * edge, d_full - (d_full @ edge) * edge, atol=5e-4)
    assert abs(d_obs @ edge) < 0.5 * abs(d_full @ edge) + 1e-4
    off = Registrar(RegistrationParams(min_observability=0.0)).register(
        transform_points(T_ERR, sp), sc, sn @ T_ERR[:3, :3].T, tp, tc, tn)
    np.testing.assert_array_equal(off.observed, off.transformation)


def test_a_registration_nested_in_another_leaves_it_unchanged(box_views):
    """register keeps no per-call state on the Registrar: a registration of another view
    against another model run in the middle of one (from a callback, or another thread)
    does not change its result."""
    from regrasp_perception.core import registration as reg
    (tp, tc, tn), (sp, sc, sn) = box_views
    rng = np.random.default_rng(0)
    a_args = (transform_points(T_ERR, sp + rng.normal(0, 0.0005, sp.shape)), sc, sn @ T_ERR[:3, :3].T, tp, tc, tn)
    # B: the roles swapped and 5 cm off: another view, another model, refused.
    shift = from_rotvec_translation([0, 0, 0], [0.05, 0.0, 0.0])
    b_args = (transform_points(shift, tp), tc, tn, sp, sc, sn)
    fresh = Registrar(RegistrationParams()).register(*a_args)
    registrar = Registrar(RegistrationParams())
    inner = []

    def icp_then_register_b(src, tgt, colored, init=None):
        T = Registrar.multiscale_icp(registrar, src, tgt, colored, init)
        if not inner:
            inner.append(None)                      # B's own ICP runs plain
            inner[0] = registrar.register(*b_args)
        return T

    registrar.multiscale_icp = icp_then_register_b
    nested = registrar.register(*a_args)
    assert len(inner) == 1 and not inner[0].accepted and inner[0].decision == reg.DISAGREES, inner[0].message
    assert nested.accepted and fresh.accepted, (nested.message, fresh.message)
    assert (nested.method, nested.decision, nested.tier) == (fresh.method, fresh.decision, fresh.tier)
    # Open3D's parallel reductions may differ in the last bits from run to run.
    np.testing.assert_allclose(nested.transformation, fresh.transformation, atol=1e-9)
    assert nested.fitness == pytest.approx(fresh.fitness, abs=1e-9)
    assert vars(registrar).keys() == {"params", "multiscale_icp"}


def test_the_result_says_its_decision_and_the_criteria_behind_it(box_views):
    """Accepted: which bounds held the correction (normal, handover, turn, slip) and what
    was refused before; refused: every attempt's failed criteria, as data."""
    from regrasp_perception.core import registration as reg
    (tp, tc, tn), (sp, sc, sn) = box_views
    ok = Registrar(RegistrationParams()).register(transform_points(T_ERR, sp), sc, sn @ T_ERR[:3, :3].T, tp, tc, tn)
    assert ok.decision == reg.ACCEPTED and ok.tier == "normal", ok.message
    assert ok.reasons[0].criterion == "bounds" and ok.reasons[0].method == "colored_icp"
    assert "within the normal bounds" in ok.reasons[0].text, ok.reasons
    # 5 cm off: refused; colored ICP for its correction's size, the kinematic pose for its overlap.
    far = Registrar(RegistrationParams()).register(
        transform_points(from_rotvec_translation([0, 0, 0], [0.05, 0, 0]), sp), sc, sn, tp, tc, tn)
    assert not far.accepted and far.decision == reg.DISAGREES and far.tier == ""
    by_method = {}
    for r in far.reasons:
        by_method.setdefault(r.method, set()).add(r.criterion)
    assert set(by_method) == {"colored_icp", "point_to_plane", "kinematic"}, far.reasons
    assert "fitness" in by_method["kinematic"], far.reasons
    assert [r.text for r in far.reasons if r.method == "kinematic"] == [
        a.reason for a in far.attempts if a.method == "kinematic"]
    # A 50 deg turn right after a handover: accepted in the turn tier, and refused with the
    # gain criterion when the turn tier asks for more than it brings.
    E = _about(sp.mean(axis=0), [np.radians(50.0), 0, 0])
    src, srn = transform_points(E, sp), sn @ E[:3, :3].T
    turn = Registrar(RegistrationParams()).register(src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert turn.decision == reg.ACCEPTED and turn.tier == "turn", turn.message
    strict = Registrar(RegistrationParams(handover_turn_min_gain=0.5)).register(
        src, sc, srn, tp, tc, tn, unverified_handover=True)
    assert any(r.criterion == "gain" and r.method == "colored_icp" for r in strict.reasons), strict.reasons
    # Nothing of the model near the view: refused for the overlap.
    none = Registrar(RegistrationParams()).register(sp + [1.0, 0, 0], sc, sn, tp, tc, tn)
    assert none.decision == reg.NO_OVERLAP and [r.criterion for r in none.reasons] == ["overlap"]
