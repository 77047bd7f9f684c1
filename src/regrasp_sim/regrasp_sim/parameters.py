"""Parameters of sim_node, declared once (ROS-free: the YAML test and the docs tool use it).

Defaults of physics and sensing come from the core's PhysicsConfig and SensorConfig;
the rest are the node's own. Adding a parameter is one line here (and its use).
"""
from __future__ import annotations

from dataclasses import dataclass

from .core.model_builder import PhysicsConfig
from .core.sensors import SensorConfig
from .core.world import OBSERVER_VIEW
from .parameter_spec import param, params_of, render_yaml, to_core

NODE_NAME = "regrasp_sim"
MAX_W, MAX_H = PhysicsConfig.max_render_size


@dataclass
class SimParams:
    timestep: float = param(PhysicsConfig.timestep, "Physics timestep; contact solref follows as 2 x timestep "
                            "(the pair that holds objects in the pinch).", "s", (1e-4, 0.01))
    idle_real_time_factor: float = param(1.0, "Sim/wall speed when nothing is commanded (saves CPU); 0 = unlimited.",
                                         "", (0.0, 1000.0), dynamic=True)
    busy_real_time_factor: float = param(0.0, "Sim/wall speed while a trajectory runs; 0 = as fast as possible.",
                                         "", (0.0, 1000.0), dynamic=True)
    joint_state_rate: float = param(50.0, "/joint_states publishing rate, in sim time.", "Hz", (1.0, 10000.0),
                                    dynamic=True)
    clock_rate: float = param(100.0, "/clock publishing rate, in sim time.", "Hz", (1.0, 10000.0), dynamic=True)
    ground_truth_rate: float = param(10.0, "Ground-truth object pose rate, in sim time.", "Hz", (0.1, 10000.0),
                                     dynamic=True)
    max_publish_rate_wall: float = param(100.0, "Cap on each of those rates in wall-clock time (the sim may run "
                                         "20x faster than real time).", "Hz", (1.0, 10000.0), dynamic=True)
    image_rate: float = param(1.0, "Color/depth/camera_info publishing rate, wall clock; 0 = off (captures "
                              "still work).", "Hz", (0.0, 30.0))
    image_width: int = param(320, "Published image width.", "px", (16, MAX_W), dynamic=True)
    image_height: int = param(240, "Published image height.", "px", (16, MAX_H), dynamic=True)
    capture_width: int = param(SensorConfig.width, "Capture service image width.", "px", (16, MAX_W), core="width")
    capture_height: int = param(SensorConfig.height, "Capture service image height.", "px", (16, MAX_H),
                                core="height")
    max_range: float = param(SensorConfig.max_range, "Default capture range: farther points are dropped.", "m",
                             (0.1, 10.0))
    sensor_seed: int = param(SensorConfig.seed, "Seed of the per-joint encoder bias (the robot's calibration "
                             "error).", "", (0, 2**31 - 1), core="seed")
    joint_noise_std: float = param(SensorConfig.joint_noise_std, "Encoder white noise.", "rad", (0.0, 0.1))
    joint_bias_std: float = param(SensorConfig.joint_bias_std, "Per-joint encoder bias std.", "rad", (0.0, 0.1))
    depth_noise: bool = param(SensorConfig.depth_noise, "Depth corruption on (the depth_* and grazing settings).")
    depth_sigma_base: float = param(SensorConfig.depth_sigma_base, "Depth noise std at 0.4 m.", "m", (0.0, 0.1))
    depth_sigma_quad: float = param(SensorConfig.depth_sigma_quad, "Depth noise growth: + this * (z - 0.4)^2.", "m",
                                    (0.0, 0.1))
    depth_quantization: float = param(SensorConfig.depth_quantization, "Disparity quantization step at 1 m, grows "
                                      "with z^2; 0 = off.", "m", (0.0, 0.1))
    grazing_angle_deg: float = param(SensorConfig.grazing_angle_deg, "Pixels seen more obliquely than this are "
                                     "dropped.", "deg", (0.0, 90.0))
    depth_dropout: float = param(SensorConfig.depth_dropout, "Fraction of randomly missing depth pixels.", "",
                                 (0.0, 1.0))
    rgb_noise_std: float = param(SensorConfig.rgb_noise_std, "Color noise std on the 0..255 scale; 0 = off.", "",
                                 (0.0, 255.0))
    gripper_effort: float = param(PhysicsConfig.gripper_effort, "Default gripper effort limit (the URDF's).", "N*m",
                                  (0.01, 100.0))
    grasp_failure_rate: float = param(0.0, "Fraction of handover closings whose fingers slide off the object "
                                      "(failure injection, as in the paper's Fig. 7); 0 = off.", "", (0.0, 1.0))
    grasp_failure_seed: int = param(0, "Seed of the grasp-failure draws.", "", (0, 2**31 - 1))
    gripper_timeout: float = param(2.0, "Default gripper settle time limit, sim time.", "s", (0.01, 600.0),
                                   dynamic=True)
    trajectory_timeout: float = param(1.0, "Default time allowed after a trajectory's end to reach the goal, sim "
                                      "time.", "s", (0.0, 600.0), dynamic=True)
    initial_object: str = param("", "Object loaded at start-up (built-in name or mesh path); empty = none.")
    initial_arm: str = param("left", "Arm holding initial_object.", choices=("left", "right"))
    initial_seed: int = param(0, "Grasp seed for initial_object.", "", (0, 2**31 - 1))
    ground_truth_dir: str = param("/tmp/regrasp_sim_ground_truth", "Where the true mesh of the loaded object is "
                                  "written.")
    observer_width: int = param(640, "render_observer picture width when the request gives 0.", "px",
                                (16, MAX_W), dynamic=True)
    observer_height: int = param(480, "render_observer picture height when the request gives 0.", "px",
                                 (16, MAX_H), dynamic=True)
    observer_azimuth: float = param(OBSERVER_VIEW[0], "Default observer camera azimuth (base_link; 180 = in "
                                    "front of the robot looking back at it).", "deg", (-360.0, 360.0), dynamic=True)
    observer_elevation: float = param(OBSERVER_VIEW[1], "Default observer camera elevation (< 0 = from above).",
                                      "deg", (-90.0, 90.0), dynamic=True)
    observer_distance: float = param(OBSERVER_VIEW[2], "Default observer camera distance from its aim point.", "m",
                                     (0.1, 20.0), dynamic=True)

    def physics(self) -> PhysicsConfig:
        return to_core(self, PhysicsConfig, contact_solref=(2.0 * self.timestep, 1.0))

    def sensors(self) -> SensorConfig:
        return to_core(self, SensorConfig)


PARAMS = params_of(SimParams)


def defaults() -> dict:
    return {p.name: p.default for p in PARAMS}


def render() -> str:
    return render_yaml(NODE_NAME, PARAMS, [
        "Parameters of sim_node with their defaults, generated from regrasp_sim/parameters.py by",
        "python -m regrasp_executive.tools.write_parameters (test_config.py checks it is current).",
        "Reference: docs/parameters.md."])
