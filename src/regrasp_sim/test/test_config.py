"""config/sim.yaml is the declarations' (parameters.py): every parameter, its default, its rules."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from regrasp_sim.core.model_builder import PhysicsConfig
from regrasp_sim.core.sensors import SensorConfig
from regrasp_sim.parameter_spec import from_values, params_of
from regrasp_sim.parameters import NODE_NAME, PARAMS, SimParams, defaults, render

yaml = pytest.importorskip("yaml")
YAML = Path(__file__).resolve().parents[1] / "config" / "sim.yaml"


def flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        out.update(flatten(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
    return out


def test_yaml_matches_defaults():
    assert YAML.read_text() == render(), "regenerate: python -m regrasp_executive.tools.write_parameters"
    params = flatten(yaml.safe_load(YAML.read_text())[NODE_NAME]["ros__parameters"])
    assert params == defaults()
    assert all(type(params[p.name]) is type(p.default) for p in PARAMS)


def test_every_parameter_is_described_and_its_default_is_valid():
    for p in PARAMS:
        assert p.description and p.check(p.default) == "", p.name


def test_defaults_are_the_cores():
    """The node starts the world with the core's own physics and sensor defaults."""
    cfg = SimParams()
    assert cfg.sensors() == SensorConfig()
    assert cfg.physics() == dataclasses.replace(PhysicsConfig(), contact_solref=(2 * PhysicsConfig.timestep, 1.0))


def test_bad_values_are_named():
    by_name = {p.name: p for p in params_of(SimParams)}
    assert "outside [1.0, 10000.0]" in by_name["clock_rate"].check(0.0)
    assert "clock_rate" in by_name["clock_rate"].check(0.0)
    assert "not one of left, right" in by_name["initial_arm"].check("middle")
    assert "expected an integer" in by_name["image_width"].check(320.5)
    assert from_values(SimParams, {"clock_rate": 50.0}).clock_rate == 50.0
