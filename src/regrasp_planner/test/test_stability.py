"""The grasp-stability model (core/stability.py) on hand-built scenes: a box, a thin ring."""
import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from regrasp_planner.core import stability as st
from regrasp_planner.core.grasps import Hull

BOX = (0.05, 0.24, 0.08)      # across the pads (x), long (y), tall (z): m
DENSITY = 300.0               # kg/m^3: a 0.29 kg box


def box_surface(size=BOX, step=0.002):
    """Points on the box's six faces on a `step` grid (a model seen all round)."""
    ex = np.asarray(size) / 2
    out = []
    for ax in range(3):
        u, v = [a for a in range(3) if a != ax]
        gu = np.arange(-ex[u], ex[u] + 1e-9, step)
        gv = np.arange(-ex[v], ex[v] + 1e-9, step)
        U, V = np.meshgrid(gu, gv)
        for s in (-1, 1):
            p = np.zeros((U.size, 3))
            p[:, u], p[:, v], p[:, ax] = U.ravel(), V.ravel(), s * ex[ax]
            out.append(p)
    return np.vstack(out)


@pytest.fixture(scope="module")
def gm(grippers):
    return grippers["left"]


@pytest.fixture(scope="module")
def grip(gm):
    return st.GripModel.of(gm)


def box_grasp(gm, y=0.0, depth=0.0):
    """Pads on the box's +-x faces at height y along it, fingers down from above (-z), the
    pads' centers `depth` below the top face's level less 30 mm."""
    p1, p2 = np.array([BOX[0] / 2, y, -depth]), np.array([-BOX[0] / 2, y, -depth])
    pose, w = gm.hand_pose_for_contacts(p1, p2, np.array([0.0, 0.0, -1.0]))
    return pose, w


def tour_rotations(n=40, seed=0):
    """Hand orientations (world <- hand) all round: the weight along every direction."""
    return list(Rotation.random(n, random_state=seed).as_matrix())


def mass_of(size=BOX):
    return DENSITY * float(np.prod(size))


def test_the_coefficients_are_the_sims(gm):
    from regrasp_sim.core.limits import robot_limits
    from regrasp_sim.core.model_builder import PhysicsConfig
    c = st.contact_coefficients()
    assert (c.friction, c.torsion) == tuple(PhysicsConfig().friction[:2])
    # The pinch force by virtual work on the planner's gripper model = the sim's measure.
    assert st.pinch_force(gm, c.effort) == pytest.approx(robot_limits().pinch_force, rel=0.02)


def test_a_grasp_through_the_center_of_mass_holds_in_every_orientation(gm, grip):
    pts = box_surface()
    pose, w = box_grasp(gm)
    h = st.hold_margin(pts, pose, gm, w, grip, mass_of(), com=np.zeros(3), com_error=0.005,
                       rotations=tour_rotations())
    assert h.margin > 0, h.why()
    assert h.patch > 0.5          # flat faces under every fingertip
    # The pivot is the patches' center, 13 mm above the contacts (the pads reach past the
    # box's top less than past its middle): that lever and the 5 mm bound.
    assert h.lever < 0.025


def test_the_same_box_held_60mm_off_center_with_low_friction_does_not(gm, grip):
    pts = box_surface()
    pose, w = box_grasp(gm, y=0.06)
    slippery = dataclasses.replace(grip, friction=0.3)
    h = st.hold_margin(pts, pose, gm, w, slippery, mass_of(), com=np.zeros(3), com_error=0.005,
                       rotations=tour_rotations())
    assert h.margin < 0, h.why()
    assert h.limits == "torque"
    assert "torque" in h.why()
    # At the center the same friction holds it: the lever decides, not the friction alone.
    pose0, _ = box_grasp(gm)
    assert st.hold_margin(pts, pose0, gm, w, slippery, mass_of(), np.zeros(3), 0.005, tour_rotations()).margin > 0


def test_a_rim_grasp_has_a_small_contact_patch(gm, grip):
    """Pads across the rim of an open tray (4 mm of wall above the pads' lower end) touch a
    sliver of their faces; across a box's faces, most of them."""
    rim_top = box_surface((BOX[0], 0.10, 0.004))
    rim_top = rim_top[np.abs(rim_top[:, 2]) < 0.002 - 1e-9]     # the walls only: open above and below
    pose, w = box_grasp(gm)
    rim = st.hold_margin(rim_top, pose, gm, w, grip, 0.05, np.zeros(3), 0.005, tour_rotations())
    face = st.hold_margin(box_surface(), pose, gm, w, grip, mass_of(), np.zeros(3), 0.005, tour_rotations())
    assert 0 < rim.patch < 0.1
    assert rim.patch < 0.2 * face.patch
    assert "small contact patch" in rim.why()


def test_a_pad_over_nothing_does_not_hold(gm, grip):
    pts = box_surface()
    pts = pts[pts[:, 0] < 0.0]                        # the +x half is missing: nothing under side A
    pose, w = box_grasp(gm)
    h = st.hold_margin(pts, pose, gm, w, grip, mass_of(), np.zeros(3), 0.005, tour_rotations())
    assert h.margin == -1.0 and h.limits == "no contact"


def test_a_grasp_that_holds_upright_may_not_hold_turned(gm, grip):
    """The bulk hangs 40 mm past the contact line along the fingers: with the fingers
    pointing down the weight pulls along the lever (no torque); turned sideways it turns the
    object out of the pads. Only the tour's orientations decide."""
    pts = box_surface()
    com = np.array([0.0, 0.0, -0.04])                 # below the contact line (fingers point -z)
    pose, w = box_grasp(gm)
    down = np.eye(3)                                  # hand z up: the fingers (-z) point down
    side = Rotation.from_euler("y", 90, degrees=True).as_matrix()   # turned about the closing axis
    light = dataclasses.replace(grip, friction=0.3)
    hd = st.hold_margin(pts, pose, gm, w, light, mass_of(), com, 0.0, [down])
    hs = st.hold_margin(pts, pose, gm, w, light, mass_of(), com, 0.0, [down, side])
    assert hd.margin > 0 and hs.margin < 0
    assert hs.worst_rotation == 1
    # Given no tour, the worst of all directions: never better than any tour.
    assert st.hold_margin(pts, pose, gm, w, light, mass_of(), com, 0.0, None).margin <= hs.margin + 1e-9


def test_the_center_of_mass_bound_grows_with_the_unseen_part_and_lowers_the_margin(gm, grip):
    full = box_surface()
    seen = full[full[:, 1] < 0.09]                   # the last 30 mm of one end never seen
    c_full, e_full = st.com_estimate(Hull.of(full), full)
    c_part, e_part = st.com_estimate(Hull.of(seen), seen)
    assert e_full == pytest.approx(0.005)            # the floor: seen all round
    assert e_part > e_full + 0.005
    # The true center lies within the bound of the partial estimate.
    assert np.linalg.norm(c_part) <= e_part
    pose, w = box_grasp(gm, y=0.02)
    m_sure = st.hold_margin(full, pose, gm, w, grip, mass_of(), np.zeros(3), 0.0, tour_rotations()).margin
    m_unsure = st.hold_margin(full, pose, gm, w, grip, mass_of(), np.zeros(3), 0.02, tour_rotations()).margin
    assert m_unsure < m_sure


def test_a_larger_kinematic_error_widens_the_clearance():
    small, large = st.clearances(0.001), st.clearances(0.004)
    assert large.hands > small.hands and large.object > small.object
    # Two hands each off by e may be 2 e closer than modeled.
    assert large.hands - small.hands == pytest.approx(2 * 0.003)
    with pytest.raises(ValueError, match="not finite"):
        st.clearances(float("nan"))


def test_release_is_refused_when_the_taker_would_not_hold_or_is_not_on_the_grasp():
    assert st.taker_holds(0.5, 0.050, 0.050, 0.004) == (True, "")
    ok, why = st.taker_holds(-0.2, 0.050, 0.050, 0.004)
    assert not ok and "would not hold" in why
    ok, why = st.taker_holds(0.5, 0.040, 0.050, 0.004)
    assert not ok and "closed past" in why
    ok, why = st.taker_holds(0.5, 0.058, 0.050, 0.004)
    assert not ok and "short of" in why


def test_surface_a_hand_covers_does_not_widen_the_center_of_mass_bound():
    """The hand holding the object hides the surface under it (its self filter removes the
    points there), but its pads bound the object: that is no part left unseen."""
    full = box_surface()
    under_hand = (np.abs(full[:, 1]) < 0.03) & (np.abs(full[:, 0]) > BOX[0] / 2 - 1e-6)
    pts = full[~under_hand]
    hull = Hull.of(pts)
    _, e_open = st.com_estimate(hull, pts)
    _, e_covered = st.com_estimate(hull, pts, covered=lambda x: np.abs(x[:, 1]) < 0.04)
    assert e_open > 0.01 and e_covered == pytest.approx(0.005)


def test_the_nominal_margin_is_the_margin_without_the_center_of_mass_bound(gm, grip):
    pose, w = box_grasp(gm, y=0.03)
    pts = box_surface()
    bounded = st.hold_margin(pts, pose, gm, w, grip, mass_of(), np.zeros(3), 0.02, tour_rotations())
    exact = st.hold_margin(pts, pose, gm, w, grip, mass_of(), np.zeros(3), 0.0, tour_rotations())
    assert bounded.nominal == pytest.approx(exact.margin) and exact.nominal == exact.margin
    assert bounded.nominal > bounded.margin
