"""executive_node over DDS: the rule between two nodes' parameters, checked when a session starts."""
from __future__ import annotations

import pytest

pytestmark = pytest.mark.integration


def test_a_planner_that_may_search_past_the_planning_timeout_is_refused(run_node, ros_node, tmp_path):
    """time_budget 40 s x the planner's hard stop 1.6 = 64 s > planning_timeout 60 s: a plan
    found late would be thrown away, so the session is refused before anything moves. Set
    back to 25 s over DDS, the same request is accepted."""
    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from regrasp_interfaces.srv import StartModeling
    from regrasp_testing import call_service, package_config

    run_node("regrasp_planner", "planner_node", params_file=package_config("regrasp_planner", "planner.yaml"),
             params={"time_budget": 40.0})
    run_node("regrasp_executive", "executive_node", params_file=package_config("regrasp_executive", "executive.yaml"),
             params={"results_root": str(tmp_path), "record_bag": False, "peer_wait": 20.0})
    # Stand-ins for the two peers this test does not need: the check runs once all three
    # are in the graph.
    stand_ins = [rclpy.create_node(name) for name in ("regrasp_sim", "regrasp_perception")]
    try:
        start = ros_node.create_client(StartModeling, "/regrasp/start_modeling")
        r = call_service(ros_node, start, StartModeling.Request(object="mug", output_dir=str(tmp_path / "a")),
                         timeout=60)
        assert not r.accepted
        assert "64 s" in r.message and "planning_timeout is 60 s" in r.message, r.message

        set_cli = ros_node.create_client(SetParameters, "/regrasp_planner/set_parameters")
        req = SetParameters.Request(parameters=[Parameter("time_budget", value=25.0).to_parameter_msg()])
        assert call_service(ros_node, set_cli, req).results[0].successful
        r = call_service(ros_node, start, StartModeling.Request(object="mug", output_dir=str(tmp_path / "b")),
                         timeout=60)
        assert r.accepted, r.message
    finally:
        for n in stand_ins:
            n.destroy_node()
