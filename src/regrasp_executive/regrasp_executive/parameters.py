"""Parameters of executive_node, declared once (ROS-free: the YAML test and the docs tool use it).

Defaults of the session come from the core's SessionConfig; `core=` names the field a
parameter fills. Adding a parameter is one line here (and its use).
"""
from __future__ import annotations

from dataclasses import dataclass

from regrasp_sim.parameter_spec import param, params_of, render_yaml, to_core

from .core.session import SessionConfig

NODE_NAME = "regrasp_executive"
C = SessionConfig
_REST = SessionConfig(object="").rest_postures
ARM_RANGE = (-3.2, 3.2)      # rad: beyond every TALOS arm joint's limits


@dataclass
class ExecutiveParams:
    default_selector: str = param(C.selector, "Next-grasp selector when the request names none (paper: "
                                  "Algorithm 2 of the paper; the planner refuses an unknown one).", dynamic=True,
                                  core="selector")
    update_ratio_threshold: float = param(C.update_ratio_threshold, "Algorithm 3 threshold r used when the "
                                          "request gives <= 0.", "", (0.0, 0.99), dynamic=True)
    max_regrasps: int = param(C.max_regrasps, "Give up after this many successful handovers.", "", (0, 1000),
                              dynamic=True)
    replans: int = param(C.replans, "Plans tried again with fresh candidates after every candidate of a plan "
                         "failed.", "", (0, 100), dynamic=True)
    relocalize_after_disturbance: bool = param(C.relocalize_after_disturbance, "A handover attempt that pushed "
                                               "the object ends its plan: the holding hand tours its views again, "
                                               "registration re-locates the object in it, and the planner plans "
                                               "from there.", dynamic=True)
    release_load_share: float = param(C.release_load_share, "At a handover, once the giver has loosened its grip "
                                      "the taker's wrist must carry this share of the object's weight (both wrists' "
                                      "force/torque sensors), or the giver takes it back; 0 (default): not weighed -- both "
                                      "hands closed on the object also push each other through it.", "",
                                      (0.0, 1.0), dynamic=True)
    release_min_weight: float = param(C.release_min_weight, "Objects lighter than this are not weighed at a "
                                      "handover (the wrists' noise is their weight).", "kg", (0.0, 100.0),
                                      dynamic=True)
    wrist_window: float = param(0.5, "Wall time over which the wrists' force/torque readings are gathered for one "
                                "weighing (their median).", "s", (0.05, 10.0), dynamic=True)
    finish_rule: str = param(C.finish_rule, "When a session is finished: prediction = no reachable grasp is "
                             "predicted to add >= r of new surface (the measured update ratio where the selector "
                             "predicts nothing); update_ratio = the paper's Algorithm 3 (u < r); auto = "
                             "update_ratio for the paper's selector, prediction otherwise.",
                             choices=("auto", "prediction", "update_ratio"), dynamic=True)
    default_seed: int = param(C.seed, "Seed when the request gives < 0.", "", (0, 2**31 - 1), dynamic=True,
                              core="seed")
    default_arm: str = param(C.initial_arm, "Arm holding the object at the start when the request names none.",
                             choices=("left", "right"), dynamic=True, core="initial_arm")
    results_root: str = param("results", "Sessions without output_dir go to <results_root>/<session_id>.",
                              dynamic=True)
    service_timeout: float = param(8.0, "Timeout of quick calls (capture, gripper, add_view, finish check).", "s",
                                   (0.1, 3600.0), dynamic=True)
    planning_timeout: float = param(60.0, "Timeout of view and next-grasp planning and of reset/save; must exceed "
                                    "the planner's longest search (its time_budget x its hard stop), checked when "
                                    "a session starts.", "s", (1.0, 36000.0), dynamic=True)
    max_joint_speed: float = param(0.4, "Trajectories are timed so no joint moves faster (faster lets a held "
                                   "object slip).", "rad/s", (0.01, 5.0), dynamic=True)
    min_motion_time: float = param(0.6, "Shortest trajectory duration.", "s", (0.0, 60.0), dynamic=True)
    motion_timeout_margin: float = param(10.0, "Time allowed beyond a trajectory's duration (sim time).", "s",
                                         (0.0, 3600.0), dynamic=True)
    peer_wait: float = param(5.0, "A start request waits this long for missing peers before it is refused.", "s",
                             (0.0, 600.0), dynamic=True)
    watchdog_period: float = param(1.0, "How often the peers' liveness is checked.", "s", (0.05, 60.0))
    peer_missing_timeout: float = param(3.0, "A peer absent from the ROS graph this long is dead and aborts the "
                                        "session (a killed process leaves the graph after the DDS lease, 4 s with "
                                        "scripts/fastdds_profile.xml).", "s", (0.1, 600.0), dynamic=True)
    joint_states_timeout: float = param(5.0, "No /joint_states this long from a sim still in the graph: the sim "
                                        "is pinged (its parameter service); answering, it is slow and waited for.",
                                        "s", (0.1, 600.0), dynamic=True)
    ping_timeout: float = param(2.0, "A silent peer that does not answer a ping this long is dead and aborts the "
                                "session.", "s", (0.1, 600.0), dynamic=True)
    status_period: float = param(1.0, "Status is published this often, and on every transition.", "s",
                                 (0.05, 60.0))
    record_bag: bool = param(True, "Record the session to <output_dir>/bag (rosbag2, MCAP).", dynamic=True)
    gripper_effort: float = param(0.0, "Effort for gripper commands; 0 uses the sim's default.", "N*m",
                                  (0.0, 100.0), dynamic=True)
    grasp_failure_tolerance: float = param(C.grasp_failure_tolerance, "Fingers this close to fully closed closed "
                                           "on nothing.", "rad", (0.0, 1.0), dynamic=True)
    rest_posture_left: list = param(_REST["left"], "Where the free left arm waits, clear of the held object "
                                    "(arm_left_1..7).", "rad", ARM_RANGE, length=7, dynamic=True)
    rest_posture_right: list = param(_REST["right"], "Where the free right arm waits (arm_right_1..7).", "rad",
                                     ARM_RANGE, length=7, dynamic=True)
    grasp_width_margin: float = param(C.grasp_width_margin, "Fingers closing this much past the grasp width's "
                                      "position missed.", "rad", (0.0, 1.0), dynamic=True)
    gripper_open_position: float = param(C.gripper_open, "Gripper joint command that opens the fingers fully.",
                                         "rad", (-1.5, 1.5), dynamic=True, core="gripper_open")
    gripper_closed_position: float = param(C.gripper_closed, "Gripper joint command that closes the fingers "
                                           "fully.", "rad", (-1.5, 1.5), dynamic=True, core="gripper_closed")

    write_report: bool = param(True, "Write <output_dir>/report.html (pictures, plots, the summary) when a "
                               "session ends.", dynamic=True)
    grasp_pictures: bool = param(True, "Ask the sim for an observer's picture of each grasp (at the start and "
                                 "after each handover) for the report.", dynamic=True)

    def session(self, **request) -> SessionConfig:
        """The session's config: these defaults, then what the request sets."""
        rest = {"left": [float(v) for v in self.rest_posture_left],
                "right": [float(v) for v in self.rest_posture_right]}
        return to_core(self, SessionConfig, rest_postures=rest, **request)


PARAMS = params_of(ExecutiveParams)


def relations(v: dict) -> list[str]:
    """Rules between parameters (each value alone is checked by its range)."""
    if v["gripper_open_position"] == v["gripper_closed_position"]:
        return ["gripper_open_position and gripper_closed_position are equal"]
    return []


def defaults() -> dict:
    return {p.name: p.default for p in PARAMS}


def render() -> str:
    return render_yaml(NODE_NAME, PARAMS, [
        "Parameters of executive_node with their defaults, generated from regrasp_executive/parameters.py by",
        "python -m regrasp_executive.tools.write_parameters (test_parameters.py checks it is current).",
        "Reference: docs/parameters.md."])
