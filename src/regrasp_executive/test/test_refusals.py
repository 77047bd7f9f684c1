"""StartModeling refuses, before anything moves, an object the robot cannot model: the
service answers accepted = false with the measured reason and the limit, and the
executive stays idle (real executive process, over DDS)."""
import pytest
import trimesh

from regrasp_testing import call_service, package_config, wait_for

pytestmark = pytest.mark.integration


def test_start_modeling_refuses_what_cannot_be_modeled_and_stays_idle(run_node, ros_node, tmp_path):
    from regrasp_interfaces.msg import ModelingStatus
    from regrasp_interfaces.srv import StartModeling
    from regrasp_sim.core.limits import robot_limits

    limits = robot_limits()
    fruit = tmp_path / "fruit.stl"
    trimesh.creation.icosphere(4, 0.0225).export(fruit)                 # 45 mm across
    brick = tmp_path / "brick.stl"
    trimesh.creation.box((0.2, 0.2, 0.084)).export(brick)               # 1.34 kg at the default density
    plank = tmp_path / "plank.stl"
    trimesh.creation.box((0.40, 0.05, 0.05)).export(plank)
    garbage = tmp_path / "garbage.stl"
    garbage.write_bytes(b"solid x\nthis is not a mesh\n")
    # Only the executive runs: a refusal must not need (or move) the sim.
    cfg = package_config("regrasp_executive", "executive.yaml")
    run_node("regrasp_executive", "executive_node", params_file=cfg if cfg.exists() else None,
             params={"results_root": str(tmp_path / "results")})
    statuses = []
    ros_node.create_subscription(ModelingStatus, "/regrasp/status", statuses.append, 50)
    cli = ros_node.create_client(StartModeling, "/regrasp/start_modeling")
    assert cli.wait_for_service(timeout_sec=90), "executive not up"
    cases = [
        (fruit, f"too small for two hands side by side: 45 mm across: a second grasp beside this one needs "
                f"{limits.two_hand_length * 1000:.0f} mm"),
        (brick, f"too heavy or too slippery for the grip: 1.34 kg weighs 13.2 N"),
        (plank, "too big for the camera field of view: bounding-box diagonal 0.406 m > 0.310 m"),
        (garbage, "is unreadable"),
    ]
    for path, expected in cases:
        r = call_service(ros_node, cli, StartModeling.Request(object=str(path), output_dir=str(tmp_path / "out")),
                         timeout=120)
        assert not r.accepted, path
        assert expected in r.message, r.message
        assert r.session_id == ""
    # Idle throughout: every status since start says so, and no output was written.
    wait_for(lambda: (__import__("rclpy").spin_once(ros_node, timeout_sec=0.2), len(statuses) >= 2)[1], 30,
             what="two status messages")
    assert {s.state for s in statuses} == {ModelingStatus.STATE_IDLE}, [s.state_name for s in statuses]
    assert not (tmp_path / "out").exists()
