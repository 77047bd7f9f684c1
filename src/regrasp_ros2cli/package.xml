<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>regrasp_ros2cli</name>
  <version>0.1.0</version>
  <description>The project's stand-in for ros2cli where it is not installed (the PyPI-wheel environment): a `ros2`
    command with the real syntax and output for run, service, topic, param, interface and bag. Built only
    where the real ros2cli is absent (scripts/setup.sh skips it otherwise).</description>
  <maintainer email="regrasp@example.org">regrasp developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- Not in rosdep: installed from PyPI by scripts/setup.sh (scripts/requirements/python.txt): rosbags. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_srvs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
