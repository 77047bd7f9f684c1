"""config/planner.yaml is the declarations' (parameters.py), whose defaults are the core's."""
from pathlib import Path

import yaml

from regrasp_planner.core.planner import PlannerConfig
from regrasp_planner.parameters import NODE_NAME, PARAMS, PlannerParams, defaults, relations, render

CONFIG = Path(__file__).resolve().parents[1] / "config" / "planner.yaml"


def _flatten(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def test_yaml_matches_defaults():
    assert CONFIG.read_text() == render(), "regenerate: python -m regrasp_executive.tools.write_parameters"
    assert dict(_flatten(yaml.safe_load(CONFIG.read_text())[NODE_NAME]["ros__parameters"])) == defaults()


def test_declared_defaults_are_the_core_defaults():
    assert PlannerParams().core() == PlannerConfig()
    for p in PARAMS:
        assert p.description and p.check(p.default) == "", p.name


def test_rules_between_parameters():
    assert relations(defaults()) == []
    bad = {**defaults(), "view.min_distance": 1.0, "view.max_distance": 0.6}
    assert relations(bad) == ["view.min_distance 1.0 exceeds view.max_distance 0.6"]
    depths = {p.name: p for p in PARAMS}["grasps.depths"]
    assert "grasps.depths[1]" in depths.check([0.01, 0.2]) and depths.check([]) != ""
