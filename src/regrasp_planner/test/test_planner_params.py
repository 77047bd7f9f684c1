"""config/planner.yaml and the node's declared parameters say the same thing."""
from pathlib import Path

import yaml

from regrasp_planner.planner_node import PARAMS

CONFIG = Path(__file__).resolve().parents[1] / "config" / "planner.yaml"


def _flatten(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def test_every_yaml_parameter_is_declared_with_its_default():
    params = dict(_flatten(yaml.safe_load(CONFIG.read_text())["regrasp_planner"]["ros__parameters"]))
    assert set(params) <= set(PARAMS), f"undeclared in planner_node.PARAMS: {sorted(set(params) - set(PARAMS))}"
    assert set(PARAMS) <= set(params), f"missing from planner.yaml: {sorted(set(PARAMS) - set(params))}"
    for name, value in params.items():
        assert value == PARAMS[name][0], f"{name}: yaml {value!r} vs declared default {PARAMS[name][0]!r}"


def test_declared_defaults_are_the_core_defaults():
    from regrasp_planner.core.planner import PlannerConfig
    c = PlannerConfig()
    pairs = {"grasps.depths": list(c.grasp_depths), "grasps.max_overhang": c.max_overhang,
             "grasps.max_com_offset": c.max_com_offset, "grasps.relaxed_com_band": c.relaxed_com_band,
             "grasps.min_contact_support": c.min_contact_support,
             "grasps.min_contact_floor": c.min_contact_floor,
             "grasps.wall_tries": c.wall_grasp_tries, "grasps.wall_max": c.wall_grasp_max,
             "grasps.max_candidates": c.max_candidates, "grasps.friction": c.friction,
             "handover.unchecked_after_each_limit": c.unchecked_after_each_limit,
             "handover.approach_distance": c.approach_distance, "handover.hand_clearance": c.hand_clearance,
             "selector": c.default_selector, "min_model_points": c.min_model_points, "time_budget": c.time_budget}
    for name, core in pairs.items():
        assert PARAMS[name][0] == core, f"{name}: declared {PARAMS[name][0]!r}, core {core!r}"
