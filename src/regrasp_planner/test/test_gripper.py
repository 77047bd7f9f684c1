"""Gripper model derived from the URDF (TALOS: opens 92 mm, fingers along -z, close along y)."""
import numpy as np
import pytest


@pytest.mark.parametrize("arm", ["left", "right"])
def test_opening_and_axes(grippers, arm):
    g = grippers[arm]
    assert 0.089 <= g.max_width <= 0.095                       # TALOS opens 92 mm
    assert abs(abs(g.closing_axis @ [0, 1, 0]) - 1) < 1e-6     # closes along y
    np.testing.assert_allclose(g.approach_axis, [0, 0, -1], atol=1e-6)   # fingers along -z
    assert g.finger_depth > 0.05
    # Derived from the fingertip geometry: the pads are 92 mm apart at the joint's upper
    # limit (0 rad) and pass each other at the lower limit (-0.96 rad).
    assert g.open_position == pytest.approx(g.upper) and g.closed_position == pytest.approx(g.lower)
    assert g.width(g.closed_position) < 0


@pytest.mark.parametrize("arm", ["left", "right"])
def test_width_position_roundtrip(grippers, arm):
    g = grippers[arm]
    for w in np.linspace(0.005, g.max_width - 1e-3, 12):
        q = g.position_for_width(w)
        assert min(g.open_position, g.closed_position) <= q <= max(g.open_position, g.closed_position)
        assert abs(g.width(q) - w) < 1e-3
    # Wider objects close less: the position moves monotonically towards "open".
    qs = [g.position_for_width(w) for w in (0.01, 0.04, 0.08)]
    assert abs(qs[2] - g.open_position) < abs(qs[1] - g.open_position) < abs(qs[0] - g.open_position)


def test_grasp_center_between_pads(grippers):
    g = grippers["left"]
    for w in (0.02, 0.05, 0.08):
        q = g.position_for_width(w)
        c = g.grasp_center(q)
        poses = g.link_poses(q)
        a = np.mean([poses[l][:3, 3] for l in g.side_a], axis=0)
        b = np.mean([poses[l][:3, 3] for l in g.side_b], axis=0)
        # The center lies between the two sides along the closing axis, on the finger axis.
        s = [(a - c) @ g.closing_axis, (b - c) @ g.closing_axis]
        assert s[0] > 0 > s[1]
        assert abs(c[0]) < 1e-6 and abs(c[1]) < 1e-3


def test_hand_pose_for_contacts_puts_pads_on_contacts(grippers):
    g = grippers["right"]
    p1, p2 = np.array([0.03, 0.0, 0.0]), np.array([-0.03, 0.0, 0.0])
    T, w = g.hand_pose_for_contacts(p1, p2, approach=np.array([0, 0, -1.0]))
    assert abs(w - 0.06) < 1e-12
    c = T[:3, :3] @ g.grasp_center_for_width(w) + T[:3, 3]
    np.testing.assert_allclose(c, 0.5 * (p1 + p2), atol=1e-9)
    np.testing.assert_allclose(T[:3, :3] @ g.closing_axis, [1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3] @ g.approach_axis, [0, 0, -1], atol=1e-9)
