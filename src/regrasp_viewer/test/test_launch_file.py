"""launch/regrasp.launch.py starts the same executables with the same parameter files as
scripts/run_nodes.sh (the `launch` package is not among the wheels: the table is compared,
and each named executable and parameter file must exist in the install space)."""
import importlib.util
import subprocess
from pathlib import Path

from regrasp_testing import INSTALL, ROOT

PKG = Path(__file__).resolve().parents[1]


def _launch_module():
    spec = importlib.util.spec_from_file_location("regrasp_launch", PKG / "launch" / "regrasp.launch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run_nodes_table(*args):
    out = subprocess.run([str(ROOT / "scripts" / "run_nodes.sh"), *args, "--list"], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    return [tuple(line.split()) for line in out.splitlines() if line.strip()]


def test_launch_file_names_the_nodes_and_params_of_run_nodes():
    mod = _launch_module()
    assert [tuple(n) for n in mod.NODES] == _run_nodes_table()
    assert [tuple(n) for n in mod.NODES] + [tuple(mod.VIEWER_NODE)] == _run_nodes_table("--viewer")
    for pkg, exe, cfg in list(mod.NODES) + [mod.VIEWER_NODE]:
        assert (INSTALL / pkg / "lib" / pkg / exe).exists(), f"{pkg}/{exe} not installed"
        assert (INSTALL / pkg / "share" / pkg / "config" / cfg).is_file(), f"{pkg}/config/{cfg} not installed"
    pkg, rviz = mod.RVIZ_CONFIG
    assert (INSTALL / pkg / "share" / pkg / "config" / rviz).is_file()
    assert (INSTALL / "regrasp_viewer" / "share" / "regrasp_viewer" / "launch" / "regrasp.launch.py").is_file()


def test_rviz_config_shows_the_session_topics_in_base_link():
    import yaml
    cfg = yaml.safe_load((PKG / "config" / "regrasp.rviz").read_text())
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "base_link"
    topics = {d["Topic"]["Value"] for d in vm["Displays"] if "Topic" in d}
    assert {"/regrasp/perception/model", "/regrasp/perception/view_cloud", "/regrasp/planner/markers",
            "/regrasp/perception/markers"} <= topics
    kinds = {d["Class"] for d in vm["Displays"]}
    assert {"rviz_default_plugins/RobotModel", "rviz_default_plugins/TF"} <= kinds
