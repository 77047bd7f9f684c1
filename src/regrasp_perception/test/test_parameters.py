"""config/perception.yaml is current: every parameter, its default, and a description."""
from pathlib import Path

import yaml

from regrasp_perception.core.model_builder import PerceptionConfig
from regrasp_perception.parameters import DESCRIPTIONS, NODE_NAME, PARAMS, defaults, relations, render

YAML = Path(__file__).resolve().parents[1] / "config" / "perception.yaml"


def flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def test_yaml_matches_defaults():
    assert YAML.read_text() == render(), "regenerate: python -m regrasp_executive.tools.write_parameters"
    params = flatten(yaml.safe_load(YAML.read_text())[NODE_NAME]["ros__parameters"])
    assert params == defaults()


def test_every_parameter_is_described_and_loads():
    assert set(defaults()) == set(DESCRIPTIONS)
    core = {k: v for k, v in defaults().items() if k in PerceptionConfig().to_flat()}
    assert PerceptionConfig.from_flat(core) == PerceptionConfig()


def test_defaults_keep_the_rules():
    assert relations(defaults()) == []
    assert all(p.check(p.default) == "" for p in PARAMS)
    assert [p.name for p in PARAMS if p.dynamic] == ["publish_recording", "publish_model"]
    bad = {**defaults(), "registration.iterations": [12]}
    assert "one value per scale" in relations(bad)[0]
