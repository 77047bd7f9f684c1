"""Messages to and from YAML by the classes' own introspection, and `ros2` without a known command."""
import subprocess

import pytest
import yaml

pytest.importorskip("regrasp_ros2cli", reason="the stand-in is built only where the real ros2cli is absent")
from regrasp_ros2cli import messages  # noqa: E402
from regrasp_ros2cli.cli import main  # noqa: E402


def test_yaml_fills_nested_fields_and_sequences_of_messages():
    from visualization_msgs.msg import MarkerArray
    from regrasp_interfaces.srv import StartModeling
    req = messages.message_from_yaml(StartModeling.Request, "{object: box, seed: 3, update_ratio_threshold: 1}")
    assert (req.object, req.seed, req.update_ratio_threshold) == ("box", 3, 1.0)
    arr = messages.message_from_yaml(MarkerArray, "{markers: [{id: 4, pose: {position: {x: 0.5}}, "
                                                  "points: [{y: 2}, {z: -1.5}]}]}")
    m = arr.markers[0]
    assert m.id == 4 and m.pose.position.x == 0.5 and [p.y for p in m.points] == [2.0, 0.0]
    assert m.points[1].z == -1.5


def test_bad_values_name_the_field():
    from regrasp_interfaces.srv import StartModeling
    with pytest.raises(messages.InterfaceError, match="no field 'objekt'"):
        messages.message_from_yaml(StartModeling.Request, "{objekt: box}")
    with pytest.raises(messages.InterfaceError, match="'seed'.*not an integer"):
        messages.message_from_yaml(StartModeling.Request, "{seed: three}")
    with pytest.raises(messages.InterfaceError, match="not a type name"):
        messages.get_interface("StartModeling")


def test_yaml_round_trip_keeps_every_field_in_declaration_order():
    from sensor_msgs.msg import JointState
    js = JointState(name=["a", "b"], position=[0.25, -1.0])
    js.header.frame_id = "base_link"
    text = messages.message_to_yaml(js)
    assert list(yaml.safe_load(text)) == ["header", "name", "position", "velocity", "effort"]
    back = messages.message_from_yaml(JointState, text)
    assert back == js


def test_long_arrays_are_truncated_like_ros2_topic_echo():
    from std_msgs.msg import Float64MultiArray
    d = yaml.safe_load(messages.message_to_yaml(Float64MultiArray(data=[float(i) for i in range(300)]), 128))
    assert len(d["data"]) == 129 and d["data"][-1] == "..." and d["data"][127] == 127.0


def test_unknown_command_says_it_is_the_stand_in(capsys):
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "stand-in" in err and "frobnicate" in err
    for cmd in ("run", "service", "topic", "param", "interface", "bag"):
        assert f"  {cmd} " in err


def test_interface_show_expands_nested_types():
    out = subprocess.run(["ros2", "interface", "show", "geometry_msgs/msg/Twist"], capture_output=True,
                         text=True, check=True).stdout
    lines = out.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("Vector3") and line.endswith("linear"))
    assert lines[i + 1:i + 4] == ["\tfloat64 x", "\tfloat64 y", "\tfloat64 z"]
