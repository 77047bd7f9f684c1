"""The held object's mass from a wrist wrench, and the hand's mass the URDF puts below the sensor."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from regrasp_common.core import robot as rd
from regrasp_common.core.robot_model import RobotModel
from regrasp_common.core.wrist_load import WristLoadError, WristLoadModel, load_from_wrench

HAND = 1.2      # kg, what the sensor carries empty
OBJECT = 0.25   # kg
G = 9.81
SUPPORT = (HAND + OBJECT) * G   # N, the arm holds up the hand and the object


@pytest.fixture(scope="module")
def robot():
    return RobotModel(rd.talos_urdf())


@pytest.mark.parametrize("rotation, force", [
    # sensor frame = world: the support points up along the sensor's z
    (np.eye(3), [0.0, 0.0, SUPPORT]),
    # hand turned 90 deg about x (sensor y = world z): the support is along the sensor's y
    (np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]), [0.0, SUPPORT, 0.0]),
    # upside down (half turn about x): the support points down the sensor's z
    (np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, -SUPPORT]),
], ids=["upright", "turned_90", "upside_down"])
def test_the_same_object_weighs_the_same_in_any_hand_orientation(rotation, force):
    load = load_from_wrench(force, [0.01, -0.2, 0.03], rotation, HAND)
    assert load.mass == pytest.approx(OBJECT, abs=1e-12)
    assert load.hand_mass == HAND and load.across == pytest.approx(0.0, abs=1e-12)


def test_force_across_gravity_is_reported_not_weighed():
    """An accelerating arm (or a touch) pushes sideways: the mass counts only the vertical part."""
    load = load_from_wrench([3.0, 0.0, SUPPORT], [0, 0, 0], np.eye(3), HAND)
    assert load.mass == pytest.approx(OBJECT) and load.across == pytest.approx(3.0)


def test_an_empty_hand_weighs_nothing_and_a_lighter_reading_is_negative():
    assert load_from_wrench([0, 0, HAND * G], [0, 0, 0], np.eye(3), HAND).mass == pytest.approx(0.0, abs=1e-12)
    assert load_from_wrench([0, 0, HAND * G - 0.3], [0, 0, 0], np.eye(3), HAND).mass < 0


@pytest.mark.parametrize("force, torque, rotation, hand, match", [
    ([0, 0, math.nan], [0, 0, 0], np.eye(3), HAND, "force .* not finite"),
    ([0, 0, 12.0], [math.inf, 0, 0], np.eye(3), HAND, "torque .* not finite"),
    ([0, 12.0], [0, 0, 0], np.eye(3), HAND, "force must be 3 numbers"),
    ([0, 0, 12.0], [0, 0, 0], 2 * np.eye(3), HAND, "not a finite 3x3 rotation"),
    ([0, 0, 12.0], [0, 0, 0], np.diag([1.0, 1.0, -1.0]), HAND, "not a finite 3x3 rotation"),   # a mirror
    ([0, 0, 12.0], [0, 0, 0], np.eye(3), math.nan, "hand mass"),
])
def test_a_reading_that_cannot_give_a_mass_is_refused(force, torque, rotation, hand, match):
    with pytest.raises(WristLoadError, match=match):
        load_from_wrench(force, torque, rotation, hand)


def _urdf_subtree_mass(urdf: str, link: str) -> float:
    """The sum of the <inertial> masses of link and the links below it, straight from the XML."""
    root = ET.fromstring(urdf)
    mass = {ln.get("name"): float(ln.find("inertial/mass").get("value")) if ln.find("inertial") is not None else 0.0
            for ln in root.iter("link")}
    children = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
    total, stack = 0.0, [link]
    while stack:
        ln = stack.pop()
        total += mass[ln]
        stack.extend(children.get(ln, []))
    return total


@pytest.mark.parametrize("link", ["wrist_left_ft_link", "wrist_right_ft_link", "wrist_left_ft_tool_link",
                                  "gripper_right_base_link", "gripper_left_inner_double_link",
                                  "gripper_left_fingertip_3_link", "arm_left_4_link", "arm_right_1_link",
                                  "base_link"])
def test_subtree_mass_is_the_urdfs(robot, link):
    assert robot.subtree_mass(link) == pytest.approx(_urdf_subtree_mass(robot.urdf, link), abs=1e-9)


def test_subtree_mass_of_an_unknown_link(robot):
    with pytest.raises(KeyError, match="no_such_link"):
        robot.subtree_mass("no_such_link")


def test_the_model_weighs_with_each_arms_own_sensor_orientation(robot):
    """Two different arm postures: each wrist's wrench is turned by its own arm's kinematics
    (swapping the arms would misweigh), from the joint state's names."""
    from regrasp_common.core.robot_model import pose_from_joint_state
    model = WristLoadModel(robot)
    assert model.hand_mass["left"] == pytest.approx(_urdf_subtree_mass(robot.urdf, "wrist_left_ft_link"))
    rng = np.random.default_rng(0)
    names = list(rd.ARM_JOINTS["left"] + rd.ARM_JOINTS["right"])
    positions = robot.positions(robot.clipped(rng.uniform(-1.5, 1.5, robot.model.nq)), names)
    masses = {"left": 0.1, "right": 0.4}
    for arm in rd.ARMS:
        R = pose_from_joint_state(robot, names, positions, rd.WRIST_FT_FRAME[arm])[:3, :3]
        support = (model.hand_mass[arm] + masses[arm]) * G * np.array([0.0, 0.0, 1.0])
        load = model.load(arm, names, positions, R.T @ support, np.zeros(3))
        assert load.mass == pytest.approx(masses[arm], abs=1e-9)
        assert load.across == pytest.approx(0.0, abs=1e-9)
        other = "right" if arm == "left" else "left"
        assert model.load(other, names, positions, R.T @ support, np.zeros(3)).across > 1.0


def test_the_model_refuses_what_cannot_orient_the_sensor(robot):
    model = WristLoadModel(robot)
    names = list(rd.ARM_JOINTS["left"])
    q = [0.1] * 7
    with pytest.raises(WristLoadError, match="unknown arm 'middle'"):
        model.load("middle", names, q, [0, 0, 12.0], [0, 0, 0])
    with pytest.raises(WristLoadError, match="lacks the right arm's arm_right_1_joint"):
        model.load("right", names, q, [0, 0, 12.0], [0, 0, 0])
    with pytest.raises(WristLoadError, match="not finite"):
        model.load("left", names, [math.nan] + q[1:], [0, 0, 12.0], [0, 0, 0])
    with pytest.raises(WristLoadError, match="7 joint names but 6 positions"):
        model.load("left", names, q[:6], [0, 0, 12.0], [0, 0, 0])


def test_the_median_mass_of_readings_and_none_to_weigh_with():
    import numpy as np
    import pytest
    from regrasp_common.core.robot import talos_urdf
    from regrasp_common.core.robot_model import RobotModel
    from regrasp_common.core.wrist_load import WristLoadError, WristLoadModel
    scale = WristLoadModel(RobotModel(talos_urdf()))
    names = list(scale.robot.joint_names)
    q = [0.0] * len(names)
    one = scale.load("left", names, q, np.array([0.0, 0.0, 10.0]), np.zeros(3)).mass
    readings = [(np.array([0.0, 0.0, 10.0 + d]), np.zeros(3)) for d in (-0.3, 0.0, 5.0)]
    # The median is robust to one outlier; with no reading there is nothing to weigh.
    assert scale.median_mass("left", names, q, readings) == pytest.approx(one, abs=0.05)
    with pytest.raises(WristLoadError, match="no left wrist readings"):
        scale.median_mass("left", names, q, [])
