"""The self filter's distance grids answer like exact distances (its sim-capture test, on
the planner's view tour, is the executive's test_self_filter_sim.py)."""
import numpy as np

from regrasp_perception.core.self_filter import RobotBody


def test_distance_grids_answer_like_exact_distances():
    """The cached per-link grids only speed the threshold test up: same answer as the exact
    (signed) distance to the posed meshes, for the small contact padding and the large one."""
    from regrasp_common.core.robot import talos_urdf
    body = RobotBody(talos_urdf())
    names, positions = ["arm_left_4_joint", "gripper_left_joint"], [-1.2, -0.3]
    hand = body.link_poses(names, positions)["gripper_left_base_link"][:3, 3]
    rng = np.random.default_rng(0)
    surf, _ = body.surface_samples(names, positions, r"gripper_left_.*", spacing=0.004)
    near = surf[rng.integers(0, len(surf), 20000)] + rng.normal(0.0, 0.006, (20000, 3))
    pts = np.vstack([near, hand + rng.uniform(-0.12, 0.12, (20000, 3))])   # at the surfaces, and anywhere
    for links, t in ((r"gripper_left_fingertip_\d_link", 0.002), (r"(gripper|wrist|arm)_left_.*", 0.015)):
        exact = body.signed_distance(pts, names, positions, links=links, inside_from=t, inside_depth=1.0) < t
        fast = body.within(pts, names, positions, [(links, t)])
        assert exact.sum() > 100
        assert np.mean(fast != exact) < 1e-3, (links, int((fast != exact).sum()))
    # Unsigned (the hand registration's gate): distance alone.
    exact = body.signed_distance(pts, names, positions, links=r"gripper_left_.*", signed=False, hand=True) < 0.012
    fast = body.within(pts, names, positions, [(r"gripper_left_.*", 0.012)], hand=True, signed=False)
    assert exact.sum() > 100 and np.array_equal(fast, exact)
