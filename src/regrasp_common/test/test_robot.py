"""The robot description's constants and parsers agree with the URDF/SRDF they describe."""
import numpy as np
import pytest

from regrasp_common.core import robot as rd


def test_gripper_positions_are_the_urdf_limits():
    urdf = rd.talos_urdf()
    for arm in rd.ARMS:
        lower, upper = rd.joint_limits(urdf, rd.GRIPPER_JOINT[arm])
        assert rd.GRIPPER_CLOSED == pytest.approx(lower, abs=1e-12)
        assert rd.GRIPPER_OPEN == pytest.approx(upper, abs=1e-12)


def test_names_exist_in_the_urdf():
    urdf = rd.talos_urdf()
    for arm in rd.ARMS:
        for j in rd.ARM_JOINTS[arm]:
            rd.joint_limits(urdf, j)            # raises for an unknown joint
        assert f'<link name="{rd.HAND_FRAME[arm]}"' in urdf
        assert f'<link name="{rd.WRIST_FT_FRAME[arm]}"' in urdf
    assert f'<link name="{rd.CAMERA_FRAME}"' in urdf or f'name="{rd.CAMERA_FRAME}"' in urdf
    with pytest.raises(KeyError, match="unknown joint"):
        rd.joint_limits(urdf, "no_such_joint")


def test_parked_posture_is_within_the_arm_limits():
    urdf = rd.talos_urdf()
    for arm in rd.ARMS:
        q = rd.parked_posture(arm)
        assert len(q) == 7
        for j, v in zip(rd.ARM_JOINTS[arm], q):
            lo, hi = rd.joint_limits(urdf, j)
            assert lo <= v <= hi, (j, v)


def test_mimic_joints_parsed_with_defaults():
    urdf = """<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>
      <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>
        <mimic joint="j1" multiplier="-2.0"/></joint>
      <joint name="j3" type="revolute"><parent link="b"/><child link="c"/>
        <mimic offset="0.5" joint="j1"/></joint></robot>"""
    assert rd.mimic_joints(urdf) == {"j2": ("j1", -2.0, 0.0), "j3": ("j1", 1.0, 0.5)}


def test_talos_fingers_mimic_their_gripper_joint():
    m = rd.mimic_joints(rd.talos_urdf())
    for arm in rd.ARMS:
        followers = [n for n, (src, _, _) in m.items() if src == rd.GRIPPER_JOINT[arm]]
        assert len(followers) >= 2, followers


def test_disabled_collision_pairs():
    srdf = """<robot name="r"><disable_collisions link1="a" link2="b" reason="Adjacent"/>
      <disable_collisions reason="Never" link2="d" link1="c"/></robot>"""
    assert rd.disabled_collision_pairs(srdf) == [("a", "b"), ("c", "d")]
    assert rd.disabled_collision_pairs("") == []
    assert len(rd.disabled_collision_pairs(rd.talos_srdf())) > 100
    with pytest.raises(ValueError, match="semantic description is not well-formed XML"):
        rd.disabled_collision_pairs("<robot><disable_collisions")


def test_origin_matrix_follows_the_urdf_rpy_convention():
    import xml.etree.ElementTree as ET
    el = ET.fromstring('<visual><origin xyz="1 2 3" rpy="0.1 0.2 0.3"/></visual>')
    r, p, y = 0.1, 0.2, 0.3
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    T = rd.origin_matrix(el)
    np.testing.assert_allclose(T[:3, :3], Rz @ Ry @ Rx, atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])
    np.testing.assert_allclose(rd.origin_matrix(ET.fromstring("<visual/>")), np.eye(4))
    assert rd.mesh_path("file:///a/b.stl") == "/a/b.stl" and rd.mesh_path("/a/b.stl") == "/a/b.stl"
