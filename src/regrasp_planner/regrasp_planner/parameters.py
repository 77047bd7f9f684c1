"""Parameters of planner_node, declared once (ROS-free: the YAML test and the docs tool use it).

Defaults come from the core's PlannerConfig; `core=` names the PlannerConfig field a
parameter fills. Adding a parameter is one line here (and its use).
"""
from __future__ import annotations

from dataclasses import dataclass

from regrasp_sim.parameter_spec import param, params_of, render_yaml, to_core

from .core import view_aware  # noqa: F401  (registers the view_aware selector)
from .core.budget import HARD_STOP
from .core.planner import PlannerConfig
from .core.selectors import selector_names

NODE_NAME = "regrasp_planner"
C = PlannerConfig


@dataclass
class PlannerParams:
    selector: str = param(C.default_selector, "Next-grasp selector used when a request leaves it empty "
                          "(paper: Algorithm 2).", choices=tuple(selector_names()), dynamic=True,
                          core="default_selector")
    srdf_file: str = param("", "SRDF with the disabled collision pairs; empty: the SRDF beside the URDF's robot "
                           "data (srdf/<robot>.srdf), or /robot_description_semantic when published.")
    view_min_distance: float = param(C.view_min_distance, "Minimum camera distance from the object center "
                                     "(paper: 0.5).", "m", (0.1, 3.0), name="view.min_distance")
    view_max_distance: float = param(C.view_max_distance, "Maximum camera distance from the object center.", "m",
                                     (0.1, 3.0), name="view.max_distance")
    view_restarts: int = param(C.view_restarts, "Random restarts per view IK after the warm starts fail.", "",
                               (0, 100), name="view.restarts")
    view_max_iterations: int = param(C.view_max_iterations, "DLS iterations per view IK attempt.", "", (1, 10000),
                                     name="view.max_iterations")
    max_candidates: int = param(C.max_candidates, "Grasp candidates kept per planning call (graph nodes = 2x).", "",
                                (1, 1000), name="grasps.max_candidates")
    grasp_samples: int = param(C.grasp_samples, "Contact samples drawn on the hull.", "", (10, 100000),
                               name="grasps.samples")
    approaches: int = param(C.approaches, "Approach directions tried around each closing axis.", "", (1, 64),
                            name="grasps.approaches")
    friction: float = param(C.friction, "Friction coefficient of the antipodal test (cone half-angle atan(mu)).",
                            "", (0.0, 2.0), name="grasps.friction")
    max_com_offset: float = param(C.max_com_offset, "Largest distance from the model's centroid to a grasp's "
                                  "contact line (the object pivots about it); relaxed only when nothing else fits.",
                                  "m", (0.0, 0.3), name="grasps.max_com_offset")
    relaxed_com_band: float = param(C.relaxed_com_band, "When max_com_offset is relaxed, handovers are tried "
                                    "nearer the center first, in bands this wide (the selector's order within a "
                                    "band).", "m", (0.001, 0.3), name="grasps.relaxed_com_band")
    min_contact_support: float = param(C.min_contact_support, "Fraction of every fingertip's face the model must "
                                       "cover at the planned contact (no rims, thin walls, edges); relaxed only "
                                       "when nothing else fits.", "", (0.0, 1.0), name="grasps.min_contact_support")
    min_contact_floor: float = param(C.min_contact_floor, "Fraction every fingertip must still cover when "
                                     "min_contact_support is relaxed (a fingertip over nothing closes on air); "
                                     "dropped last.", "", (0.0, 1.0), name="grasps.min_contact_floor")
    wall_grasp_tries: int = param(C.wall_grasp_tries, "Samples drawn for grasps across a wall (a bowl's rim, a "
                                  "fingertip inside the hull), joined to the hull's grasps when those alone fail "
                                  "(0 = none).", "", (0, 100000), name="grasps.wall_tries")
    wall_grasp_max: int = param(C.wall_grasp_max, "Most grasps across a wall kept per planning call (0 = none).", "",
                                (0, 1000), name="grasps.wall_max")
    grasp_depths: list = param(C.grasp_depths, "How much deeper than the fingertip pads' centers a grasp's "
                               "contacts are tried, deepest collision-free kept (deeper holds better).", "m",
                               (0.0, 0.05), name="grasps.depths")
    max_overhang: float = param(C.max_overhang, "Largest distance of the model's centroid past the contact line "
                                "along the fingers, with broad contacts; relaxed with them when nothing else fits.",
                                "m", (0.0, 0.3), name="grasps.max_overhang")
    approach_distance: float = param(C.approach_distance, "Back-off of the receiving/releasing hand along its "
                                     "fingers.", "m", (0.0, 0.3), name="handover.approach_distance")
    hand_clearance: float = param(C.hand_clearance, "Clearance the two hands keep from each other in planned "
                                  "postures and motions (encoder bias puts the real hands a few mm off the "
                                  "model's).", "m", (0.0, 0.05), name="handover.hand_clearance")
    unchecked_after_each_limit: bool = param(C.unchecked_after_each_limit, "Plans whose motions are checked "
                                             "against the other arm only (they may brush the object) right after "
                                             "each center-of-mass limit's rounds; false: only once every round "
                                             "with checked motions failed.", name="handover.unchecked_after_each_limit")
    handover_restarts: int = param(C.handover_restarts, "Random restarts per handover IK.", "", (0, 100),
                                   name="handover.restarts")
    handover_center_tolerance: float = param(C.handover_center_tolerance, "How far the object center may be from "
                                             "the handover point.", "m", (0.0, 0.5), name="handover.center_tolerance")
    full_graph: bool = param(C.full_graph, "Compute every edge of the graph (slow) instead of the current node's "
                             "only.", dynamic=True, name="graph.full")
    min_model_points: int = param(C.min_model_points, "Fewer model points than this: no candidate.", "",
                                  (1, 1000000), dynamic=True)
    time_budget: float = param(C.time_budget, "Planning time after which no further round of candidates starts "
                               f"and a round stops at its first handover; every search stops at {HARD_STOP} times "
                               f"it, which must stay below the executive's planning_timeout (checked when a "
                               f"session starts).", "s", (0.1, 3600.0), dynamic=True)
    max_plans: int = param(5, "Ranked handover plans returned (choice + alternatives).", "", (1, 100), dynamic=True)
    dump_dir: str = param("", "When set, every planned graph is also written there as JSON and Graphviz .dot.",
                          dynamic=True, name="graph.dump_dir")

    def core(self) -> PlannerConfig:
        return to_core(self, PlannerConfig)


PARAMS = params_of(PlannerParams)


def relations(v: dict) -> list[str]:
    """Rules between parameters (each value alone is checked by its range)."""
    out = []
    if v["view.min_distance"] > v["view.max_distance"]:
        out.append(f"view.min_distance {v['view.min_distance']} exceeds view.max_distance {v['view.max_distance']}")
    if v["grasps.min_contact_floor"] > v["grasps.min_contact_support"]:
        out.append(f"grasps.min_contact_floor {v['grasps.min_contact_floor']} exceeds grasps.min_contact_support "
                   f"{v['grasps.min_contact_support']}")
    return out


def defaults() -> dict:
    return {p.name: p.default for p in PARAMS}


def render() -> str:
    return render_yaml(NODE_NAME, PARAMS, [
        "Parameters of planner_node with their defaults, generated from regrasp_planner/parameters.py by",
        "python -m regrasp_executive.tools.write_parameters (test_planner_params.py checks it is current).",
        "Reference: docs/parameters.md."])
