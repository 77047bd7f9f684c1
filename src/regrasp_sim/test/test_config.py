"""config/sim.yaml ships every parameter the node declares, with the same defaults."""
from __future__ import annotations

from pathlib import Path

import pytest

yaml = pytest.importorskip("yaml")
pytest.importorskip("rclpy")


def test_yaml_matches_declared_parameters():
    from regrasp_sim.sim_node import PARAMETERS
    cfg = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "sim.yaml").read_text())
    params = cfg["regrasp_sim"]["ros__parameters"]
    assert set(params) == set(PARAMETERS)
    for name, (default, description) in PARAMETERS.items():
        assert params[name] == default and type(params[name]) is type(default), name
        assert description
