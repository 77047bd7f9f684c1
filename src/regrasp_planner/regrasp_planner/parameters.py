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
    wall_grasp_tries: int = param(C.wall_grasp_tries, "Samples drawn for grasps across a wall (a bowl's rim, a "
                                  "fingertip inside the hull), ranked with the hull's grasps (0 = none).", "", (0, 100000), name="grasps.wall_tries")
    wall_grasp_max: int = param(C.wall_grasp_max, "Most grasps across a wall kept per planning call (0 = none).", "",
                                (0, 1000), name="grasps.wall_max")
    grasp_depths: list = param(C.grasp_depths, "How much deeper than the fingertip pads' centers a grasp's "
                               "contacts are tried, deepest collision-free kept (deeper holds better).", "m",
                               (0.0, 0.05), name="grasps.depths")
    min_hold_margin: float = param(C.min_hold_margin, "Hold margin below which a grasp is refused: how many "
                                   "times over, less one, it carries the measured weight in its worst orientation "
                                   "(stability model); without a measured weight only grasps touching nothing are "
                                   "refused.", "", (-1.0, 100.0), name="grasps.min_hold_margin")
    firm_hold_margin: float = param(C.firm_hold_margin, "Hold margin from which a grasp is firm: firm grasps go in "
                                    "the selector's order, the others after them, steadiest first.", "",
                                    (-1.0, 100.0), name="grasps.firm_hold_margin")
    assumed_density: float = param(C.assumed_density, "Density that turns the model's hull volume into a weight "
                                   "when no weight was measured.", "kg/m^3", (1.0, 20000.0),
                                   name="grasps.assumed_density")
    approach_distance: float = param(C.approach_distance, "Back-off of the receiving/releasing hand along its "
                                     "fingers.", "m", (0.0, 0.3), name="handover.approach_distance")
    hand_clearance: float = param(C.hand_clearance, "Clearance the two hands keep from each other in planned "
                                  "postures and motions (encoder bias puts the real hands a few mm off the "
                                  "model's).", "m", (0.0, 0.05), name="handover.hand_clearance")
    handover_restarts: int = param(C.handover_restarts, "Random restarts per handover IK.", "", (0, 100),
                                   name="handover.restarts")
    handover_center_tolerance: float = param(C.handover_center_tolerance, "How far the object center may be from "
                                             "the handover point.", "m", (0.0, 0.5), name="handover.center_tolerance")
    full_graph: bool = param(C.full_graph, "Compute every edge of the graph (slow) instead of the current node's "
                             "only.", dynamic=True, name="graph.full")
    min_model_points: int = param(C.min_model_points, "Fewer model points than this: no candidate.", "",
                                  (1, 1000000), dynamic=True)
    alternative_tries: int = param(C.alternative_tries, "Once a handover has motions, the search stops after "
                                   "this many more ranked grasps in a row have none.", "", (0, 1000),
                                   name="handover.alternative_tries")
    time_budget: float = param(C.time_budget, "Planning time after which the search stops once it has a "
                               f"handover plan; every search stops at {HARD_STOP} times "
                               f"it, which must stay below the executive's planning_timeout (checked when a "
                               f"session starts).", "s", (0.1, 3600.0), dynamic=True)
    wrist_ft_weigh: bool = param(True, "Weigh the held object with the holding wrist's force/torque sensor "
                                 "(wrist_ft/<arm>) for the stability model; false, or no reading: its weight is "
                                 "assumed from the model's volume (grasps.assumed_density).", dynamic=True,
                                 name="wrist_ft.weigh")
    wrist_ft_samples: int = param(50, "Latest wrist readings whose median mass is the object's weight (one reading is about +-30 g: 50 of them, 1 s at the sim's 50 Hz, about +-4 g).", "",
                                  (1, 10000), name="wrist_ft.samples")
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
    if v["grasps.min_hold_margin"] > v["grasps.firm_hold_margin"]:
        out.append(f"grasps.min_hold_margin {v['grasps.min_hold_margin']} exceeds grasps.firm_hold_margin "
                   f"{v['grasps.firm_hold_margin']}")
    return out


def defaults() -> dict:
    return {p.name: p.default for p in PARAMS}


def render() -> str:
    return render_yaml(NODE_NAME, PARAMS, [
        "Parameters of planner_node with their defaults, generated from regrasp_planner/parameters.py by",
        "python -m regrasp_executive.tools.write_parameters (test_planner_params.py checks it is current).",
        "Reference: docs/parameters.md."])
