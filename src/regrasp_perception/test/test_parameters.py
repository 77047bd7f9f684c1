"""config/perception.yaml is current: every parameter, its default, and a description."""
from pathlib import Path

import yaml

from regrasp_perception.core.model_builder import PerceptionConfig
from regrasp_perception.parameters import DESCRIPTIONS, NODE_NAME, defaults
from regrasp_perception.tools.write_config import render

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
    assert YAML.read_text() == render(), "regenerate: python -m regrasp_perception.tools.write_config " + str(YAML)
    params = flatten(yaml.safe_load(YAML.read_text())[NODE_NAME]["ros__parameters"])
    assert params == defaults()


def test_every_parameter_is_described_and_loads():
    assert set(defaults()) == set(DESCRIPTIONS)
    core = {k: v for k, v in defaults().items() if k in PerceptionConfig().to_flat()}
    assert PerceptionConfig.from_flat(core) == PerceptionConfig()
