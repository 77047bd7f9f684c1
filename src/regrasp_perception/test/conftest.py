"""The scene the model-building tests share: the sim's checkered box in TALOS's left hand,
seen by ray casting (regrasp_perception.synthetic: exact geometry, no physics)."""
from __future__ import annotations

from types import SimpleNamespace

import pytest


@pytest.fixture(scope="session")
def box_scene():
    """urdf, box (the ObjectModel), left (SyntheticScene of the box in the left hand), names
    (the robot's joint names)."""
    from regrasp_perception.synthetic import SyntheticScene
    from regrasp_sim.core.objects import load_object
    from regrasp_common.core.robot import talos_urdf
    urdf, box = talos_urdf(), load_object("box")
    left = SyntheticScene(urdf, box.vertices, box.faces, box.vertex_colors, "left")
    return SimpleNamespace(urdf=urdf, box=box, left=left, names=left.robot.joint_names)


@pytest.fixture(scope="session")
def box_two_grasps(box_scene):
    """A two-grasp session of the box: 3 views in the left hand, a handover, 2 wrist views in
    the right hand. first/second: the captures; qs: the left views' configurations; q_h:
    the handover configuration."""
    from regrasp_perception.synthetic import synthetic_handover, view_configurations, wrist_views
    left, names = box_scene.left, box_scene.names
    qs = view_configurations(left, 3, seed=2)
    first = [left.render(names, q, noise_std=0.0007, seed=i) for i, q in enumerate(qs)]
    q_h, right = synthetic_handover(left, names, qs[-1])
    second = [right.render(names, q, noise_std=0.0007, seed=10 + i)
              for i, q in enumerate(wrist_views(right, names, q_h, 2, seed=1))]
    return SimpleNamespace(qs=qs, first=first, q_h=q_h, second=second)
