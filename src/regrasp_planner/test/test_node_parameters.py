"""planner_node as a separate process: parameters over DDS are policed by their declarations."""
from __future__ import annotations

import pytest

pytestmark = pytest.mark.integration


def _set(ros_node, client, **values):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from regrasp_testing import call_service
    req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
    return call_service(ros_node, client, req).results


def _get(ros_node, client, *names):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    from regrasp_testing import call_service
    return [parameter_value_to_python(v) for v in call_service(ros_node, client, GetParameters.Request(
        names=list(names))).values]


def test_set_parameters_over_dds_is_refused_when_out_of_range(run_node, ros_node):
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
    from regrasp_testing import call_service, package_config

    run_node("regrasp_planner", "planner_node", params_file=package_config("regrasp_planner", "planner.yaml"))
    set_cli = ros_node.create_client(SetParameters, "/regrasp_planner/set_parameters")
    get_cli = ros_node.create_client(GetParameters, "/regrasp_planner/get_parameters")

    # Out of range: refused with the parameter and its range named; nothing changes.
    [r] = _set(ros_node, set_cli, time_budget=-5.0)
    assert not r.successful and "time_budget" in r.reason and "3600" in r.reason and "-5" in r.reason, r.reason
    # A selector that does not exist.
    [r] = _set(ros_node, set_cli, selector="nonexistent")
    assert not r.successful and "paper" in r.reason, r.reason
    # Read-only: used when the node starts.
    [r] = _set(ros_node, set_cli, **{"view.min_distance": 0.6})
    assert not r.successful and "read-only" in r.reason, r.reason
    assert _get(ros_node, get_cli, "time_budget", "selector", "view.min_distance") == [25.0, "paper", 0.5]

    # A run-time parameter in range is taken.
    [r] = _set(ros_node, set_cli, time_budget=12.5)
    assert r.successful, r.reason
    assert _get(ros_node, get_cli, "time_budget") == [12.5]

    # The descriptor carries the unit, the range and read_only.
    desc = call_service(ros_node, ros_node.create_client(DescribeParameters, "/regrasp_planner/describe_parameters"),
                        DescribeParameters.Request(names=["time_budget", "view.min_distance"])).descriptors
    assert desc[0].floating_point_range[0].from_value == 0.1 and not desc[0].read_only
    assert desc[1].read_only and "m;" in desc[1].description


def test_invalid_value_at_start_stops_the_node_with_its_name(run_node):
    """A node given a bad value does not half-start: it exits at once, naming the value."""
    from regrasp_testing import wait_for

    node = run_node("regrasp_planner", "planner_node",
                    params={"grasps.friction": -1.0, "view.min_distance": 1.2, "view.max_distance": 0.7})
    wait_for(lambda: not node.alive(), 30.0, what="planner_node to exit")
    assert node.proc.returncode == 2
    log = node.log()
    line = next((ln for ln in log.splitlines() if "invalid parameters" in ln), "")
    assert "grasps.friction" in line and "-1.0" in line and "2.0" in line, log
