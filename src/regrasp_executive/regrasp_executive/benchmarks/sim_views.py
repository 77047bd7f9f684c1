"""Views of a held object captured in the MuJoCo sim, with ground truth for evaluation.

Test and benchmark data only (kept in the executive, the one package that may use sim,
planner and perception together): the sim (regrasp_sim) renders and measures, the
planner's view IK (regrasp_planner) moves the camera around the held object along the
icosahedron tour the executive would follow. Ground truth (true joints, object and camera poses) is
kept beside each capture for scoring; perception itself only ever gets what a real
robot reports (the cloud, the measured joints).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np


@dataclass
class SimView:
    points: np.ndarray            # (N, 3) optical frame (float64)
    colors: np.ndarray            # (N, 3) 0..1
    joint_names: list
    measured: np.ndarray          # measured joint positions (what perception gets)
    true_positions: np.ndarray
    camera_pose_measured: np.ndarray  # base <- camera from measured joints (as Capture returns)
    T_base_object_true: np.ndarray    # mesh frame in base (ground truth)
    T_base_camera_true: np.ndarray
    stamp: float
    view_index: int


@dataclass
class SimSession:
    object_name: str
    arm: str
    hand_in_mesh: np.ndarray      # true initial grasp: hand frame in the mesh frame
    vertices: np.ndarray
    faces: np.ndarray
    urdf: str
    views: list
    world: object = None


def _world(seed: int, bias_std: float | None, noise: bool, width: int, height: int):
    os.environ.setdefault("MUJOCO_GL", "egl")
    from regrasp_sim.core.sensors import SensorConfig
    from regrasp_sim.core.world import TalosWorld
    cfg = SensorConfig(seed=seed, width=width, height=height)
    if bias_std is not None:
        cfg.joint_bias_std = bias_std
    if not noise:
        cfg.joint_noise_std = 0.0
    return TalosWorld(sensors=cfg)


def capture_views(object_name: str = "box", arm: str = "left", seed: int = 0, n_views: int = 8,
                  width: int = 320, height: int = 240, noise: bool = True, bias_std: float | None = None,
                  keep_world: bool = False, move_time: float = 4.0) -> SimSession:
    """Reset the sim with the object in `arm`, then capture up to n_views views along the
    icosahedron tour (nearest view first, then neighbours), skipping unreachable ones."""
    from regrasp_planner.core.planner import Planner
    from regrasp_planner.core.selectors import HeldGrasp
    from regrasp_common.core import robot as rd
    from regrasp_sim.core.world import JOINT_NAMES, TRAJECTORY_JOINTS

    world = _world(seed, bias_std, noise, width, height)
    grasp = world.reset(object_name, arm, seed=seed)
    planner = Planner(world.urdf, world.srdf)
    robot = planner.robot
    G = grasp.hand_in_object
    views = []

    def snap(index: int) -> None:
        cap = world.capture(noise=noise)
        views.append(SimView(cap.points.astype(float), cap.colors.astype(float) / 255.0, list(cap.joint_names),
                             np.asarray(cap.joint_positions, float), world.true_positions(), cap.camera_pose,
                             world.object_pose(), world.frame_pose(rd.CAMERA_FRAME), cap.stamp, index))

    snap(-1)                                     # the presentation posture itself
    q = robot.configuration(JOINT_NAMES, world.true_positions())
    # The planner's tour (reachable, collision-free views, short visiting order); the
    # true mesh stands in for the model so that the held object is collision-checked too.
    tour = planner.plan_views(HeldGrasp(G, arm, grasp.width), q, model_points=world.obj.vertices, seed=seed)
    traj_names = [n for n in TRAJECTORY_JOINTS if n in list(rd.ARM_JOINTS[arm]) + list(rd.HEAD_JOINTS)]
    for sol in tour.reachable:
        if len(views) >= n_views:
            break
        target = [float(sol.q[robot.q_index(n)]) for n in traj_names]
        f = world.run_trajectory(traj_names, [move_time], [target], timeout=1.0, abort_on_collision=True)
        if not world.object_in_hand(arm):
            break
        if int(f.status) != 0:   # not SUCCESSFUL (e.g. a collision on the way): skip this view
            continue
        world.step_for(0.1)
        snap(sol.index)
    session = SimSession(object_name, arm, G, world.obj.vertices.copy(), world.obj.faces.copy(), world.urdf,
                         views, world if keep_world else None)
    if not keep_world:
        world.close()
    return session
