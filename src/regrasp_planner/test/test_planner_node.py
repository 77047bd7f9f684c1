"""planner_node as a separate process: both services over DDS, good and bad input."""
from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.integration


def _box_cloud(size, n=1500, seed=0):
    import trimesh
    m = trimesh.creation.box(extents=size)
    pts, _ = trimesh.sample.sample_surface(m, n, seed=seed)
    return np.asarray(pts)


def test_planner_services_over_dds(run_node, ros_node):
    from geometry_msgs.msg import Pose
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from regrasp_testing import call_service, package_config, wait_for
    from std_msgs.msg import String

    from regrasp_interfaces.msg import Grasp
    from regrasp_interfaces.srv import PlanNextGrasp, PlanViews
    from regrasp_common.conversions import arrays_to_cloud
    from regrasp_common.core.robot import talos_urdf

    node = run_node("regrasp_planner", "planner_node",
                    params_file=package_config("regrasp_planner", "planner.yaml"))
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    pub = ros_node.create_publisher(String, "/robot_description", qos)
    pub.publish(String(data=talos_urdf()))
    views_cli = ros_node.create_client(PlanViews, "/regrasp/planner/plan_views")
    next_cli = ros_node.create_client(PlanNextGrasp, "/regrasp/planner/plan_next_grasp")

    # The object frame is the hand frame at the initial grasp (CONVENTIONS.md): a box
    # held between the pads, centered on the grasp center.
    from regrasp_common.core.gripper import GripperModel
    from regrasp_common.core.robot_model import RobotModel
    gm = GripperModel(RobotModel(talos_urdf()), "left")
    center = gm.grasp_center_for_width(0.05)
    cloud = _box_cloud((0.10, 0.05, 0.14)) + center
    current = Grasp(id=0, arm="left", pose=Pose(), width=0.05, score=0.0)
    current.pose.orientation.w = 1.0

    answer = []

    def robot_model_ready():   # the model is built when /robot_description arrives
        answer[:] = [call_service(ros_node, views_cli, PlanViews.Request(grasp=current,
                                                                          model=arrays_to_cloud(cloud, None, "object")), timeout=60)]
        return "not received" not in answer[0].message
    wait_for(robot_model_ready, 60, interval=0.2, what="the planner's robot model")
    r = answer[0]
    assert node.alive()
    assert r.success, r.message
    assert 5 <= len(r.views) <= 20
    assert len(r.views) + len(r.unreachable_views) == 20
    for v in r.views:
        assert v.distance >= 0.5 - 1e-3
        assert len(v.joint_names) == len(v.positions) == 9
        assert 0.0 <= v.visible_fraction <= 1.0

    req = PlanNextGrasp.Request(model=arrays_to_cloud(cloud, None, "object"), current=current, history=[current],
                                selector="paper", seed=3)
    r = call_service(ros_node, next_cli, req, timeout=120)
    assert r.success, r.message
    assert r.plans and r.plans[0].grasp.arm == "right"
    p = r.plans[0]
    assert len(p.joint_names) == len(p.handover_positions) == len(p.approach_positions) == 16
    assert -0.97 <= p.expected_gripper_position <= 0.0
    assert len(r.graph.nodes) > 1 and len(r.graph.edge_from) == len(r.graph.edge_to) >= len(r.plans)
    assert len(r.graph.reachable_views) == len(r.graph.nodes) and r.graph.reachable_views[0] > 0
    assert r.graph.header.frame_id == "object" and r.graph.nodes[0].id == current.id

    # Bad input: every one answered, and the node keeps serving.
    bad = [
        (PlanNextGrasp.Request(model=arrays_to_cloud(np.zeros((0, 3)), None, "object"), current=current, history=[current],
                               selector="paper"), "no candidate"),
        (PlanNextGrasp.Request(model=arrays_to_cloud(cloud[:5], None, "object"), current=current, history=[current],
                               selector="paper"), "no candidate"),
        (PlanNextGrasp.Request(model=arrays_to_cloud(_box_cloud((0.3, 0.3, 0.3)), None, "object"), current=current,
                               history=[current], selector="paper"), "too big"),
        (PlanNextGrasp.Request(model=arrays_to_cloud(cloud, None, "object"), current=current, history=[current],
                               selector="no_such_selector"), "unknown selector"),
        (PlanNextGrasp.Request(model=arrays_to_cloud(cloud, None, "object"), current=current,
                               history=[Grasp(id=987654, arm="left", pose=current.pose)], selector="paper"),
         "unknown node"),
    ]
    for req, expect in bad:
        r = call_service(ros_node, next_cli, req, timeout=60)
        assert not r.success and expect in r.message, r.message
        assert node.alive()
    r = call_service(ros_node, views_cli, PlanViews.Request(grasp=current, model=arrays_to_cloud(cloud, None, "object")))
    assert r.success
