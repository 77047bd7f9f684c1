<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>regrasp_viewer</name>
  <version>0.1.0</version>
  <description>Seeing a session: the robot and the object frame on TF (state publisher), the RViz config and launch file, and a live 3D view in the browser.</description>
  <maintainer email="regrasp@example.org">regrasp developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- The real tf2_msgs on a native install; compat/tf2_msgs (same definition) where the
       distribution lacks it (scripts/setup.sh decides). -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>regrasp_common</exec_depend>
  <exec_depend>regrasp_perception</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- Optional, native installs only (not in the PyPI wheels): launch/regrasp.launch.py. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- Not in rosdep: installed from PyPI by scripts/setup.sh: pin (Pinocchio), viser. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>regrasp_sim</test_depend>
  <test_depend>regrasp_planner</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
