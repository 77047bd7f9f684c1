"""Shared pytest fixtures: start real nodes as separate processes and always stop them.

Every test session claims a ROS_DOMAIN_ID no other graph on the machine uses
(regrasp_executive.core.domains), so parallel runs (developers, CI) never see each
other's nodes.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

# Helpers importable by every test as `regrasp_testing` (not src/ itself: its
# package folders would shadow the installed Python packages).
sys.path.insert(0, str(Path(__file__).resolve().parent / "test_support"))
from regrasp_testing import NodeProcess  # noqa: E402

if "REGRASP_TEST_DOMAIN_FIXED" not in os.environ:
    # Held (an flock) until this pytest process ends: no other graph on the machine --
    # another test run, run_nodes.sh, a benchmark -- is given this domain meanwhile.
    from regrasp_executive.core.domains import claim  # noqa: E402
    _DOMAIN = claim()
    os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN.domain)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture
def run_node(tmp_path, request):
    """Factory: run_node(pkg, exe, params_file=None, params=None, args=()) -> NodeProcess.

    All nodes are stopped at teardown, also when the test fails; their logs are
    printed when it failed."""
    started: list[NodeProcess] = []

    def start(pkg, exe, params_file=None, params=None, args=(), env=None):
        node = NodeProcess(pkg, exe, tmp_path, params_file, params, args, env)
        started.append(node)
        return node

    yield start
    failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
    for node in reversed(started):
        node.stop()
        if failed:
            print(f"\n----- log of {node.name} (pid {node.pid}) -----\n{node.log()[-6000:]}")


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)


@pytest.fixture
def ros_node(request):
    """An rclpy node (default context, initialized for this test only) for the client side."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node(f"test_client_{os.getpid()}")
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
