<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>regrasp_sim</name>
  <version>0.1.0</version>
  <description>MuJoCo simulation of the TALOS humanoid holding an object in front of its head RGB-D camera.</description>
  <maintainer email="regrasp@example.org">regrasp developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>regrasp_interfaces</exec_depend>
  <exec_depend>regrasp_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- Not in rosdep: installed from PyPI by scripts/setup.sh (scripts/requirements/python.txt):
       mujoco, open3d, python-fcl, pin, example-robot-data, rosbags, trimesh. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
