"""config/executive.yaml and docs/parameters.md are the declarations' (parameters.py)."""
from pathlib import Path

import yaml

from regrasp_executive.core.session import SessionConfig
from regrasp_executive.parameters import NODE_NAME, PARAMS, ExecutiveParams, defaults, render
from regrasp_executive.tools.write_parameters import main, outputs

PKG = Path(__file__).resolve().parents[1]
ROOT = PKG.parents[1]


def test_yaml_matches_defaults():
    text = (PKG / "config" / "executive.yaml").read_text()
    assert text == render(), "regenerate: python -m regrasp_executive.tools.write_parameters"
    assert yaml.safe_load(text)[NODE_NAME]["ros__parameters"] == defaults()


def test_session_defaults_are_the_cores():
    assert ExecutiveParams().session(object="mug") == SessionConfig(object="mug")
    for p in PARAMS:
        assert p.description and p.check(p.default) == "", p.name
    rest = {p.name: p for p in PARAMS}["rest_posture_left"]
    assert "exactly 7" in rest.check([0.0] * 6) and "outside" in rest.check([0.0] * 6 + [4.0])


def test_generated_files_are_current():
    """docs/parameters.md and every node's YAML, as the tool would write them now."""
    assert main(["--check", str(ROOT)]) == 0, "regenerate: python -m regrasp_executive.tools.write_parameters"
    assert set(outputs()) >= {"docs/parameters.md", "src/regrasp_sim/config/sim.yaml"}
