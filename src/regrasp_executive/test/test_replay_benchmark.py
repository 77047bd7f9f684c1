"""The replay benchmark's placement errors: the symmetry-blind one sees through a turn
about an axis of symmetry, not through a shift or a turn the shape shows."""
import numpy as np

from regrasp_common.core.transforms import from_rotvec_translation
from regrasp_executive.benchmarks.replay_benchmark import Surface, _placement_error


def test_a_turn_about_the_axis_of_symmetry_lands_on_the_surface():
    from regrasp_sim.core.objects import load_object
    bowl = load_object("bowl")
    lo, hi = bowl.vertices.min(axis=0), bowl.vertices.max(axis=0)
    center = 0.5 * (lo + hi)
    axis = int(np.argmin(hi - lo))          # 150 x 150 x 60 mm: the shortest extent is its axis
    surface = Surface(bowl.vertices, bowl.faces, np.eye(4))

    def about_center(rotvec, t=(0.0, 0.0, 0.0)):
        C, Ci = np.eye(4), np.eye(4)
        C[:3, 3], Ci[:3, 3] = center, -center
        return from_rotvec_translation([0, 0, 0], t) @ C @ from_rotvec_translation(rotvec, [0, 0, 0]) @ Ci

    spin = np.zeros(3)
    spin[axis] = np.radians(70.0)
    turned = _placement_error(about_center(spin), np.eye(4), center + [0.05, 0.0, 0.0], surface)
    assert turned["mm"] > 40.0 and turned["surface_mm"] < 1.5, turned      # the same geometry (facets aside)
    tilt = np.zeros(3)
    tilt[(axis + 1) % 3] = np.radians(10.0)
    tilted = _placement_error(about_center(tilt), np.eye(4), center, surface)
    shifted = _placement_error(about_center(np.zeros(3), 0.008 * np.eye(3)[axis]),
                               np.eye(4), center, surface)
    assert tilted["surface_mm"] > 4.0 and shifted["surface_mm"] > 4.0, (tilted, shifted)
    # The floor: 3 mm samples against 1 mm ones (about 0.8 mm at the 90th percentile).
    assert _placement_error(np.eye(4), np.eye(4), center, surface)["surface_mm"] < 1.0
