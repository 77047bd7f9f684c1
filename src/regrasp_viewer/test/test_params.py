"""The shipped YAML files hold every declared parameter at its default, and nothing else."""
from pathlib import Path

import pytest
import yaml

CONFIG = Path(__file__).resolve().parents[1] / "config"


@pytest.mark.parametrize("module, node, cfg", [("state_publisher_node", "regrasp_state_publisher", "state_publisher.yaml"),
                                               ("viewer_node", "regrasp_viewer", "viewer.yaml")])
def test_yaml_matches_defaults(module, node, cfg):
    import importlib
    params = importlib.import_module(f"regrasp_viewer.{module}").PARAMS
    shipped = yaml.safe_load((CONFIG / cfg).read_text())[node]["ros__parameters"]
    assert shipped == {k: v for k, (v, _) in params.items()}
    assert all(desc for _, desc in params.values())
