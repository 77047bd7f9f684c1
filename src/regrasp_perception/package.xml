<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>regrasp_perception</name>
  <version>0.1.0</version>
  <description>Object-frame colored model from head-camera views: self-filter, voxel map, color ICP, update ratio, evaluation.</description>
  <maintainer email="regrasp@example.org">regrasp developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>regrasp_interfaces</exec_depend>
  <exec_depend>regrasp_common</exec_depend>
  <!-- The parameter declarations (regrasp_sim.parameter_spec, ros_parameters). -->
  <exec_depend>regrasp_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- Not in rosdep: installed from PyPI by scripts/setup.sh (scripts/requirements/python.txt):
       mujoco, open3d, python-fcl, pin, example-robot-data, rosbags, trimesh. -->

  <test_depend>python3-pytest</test_depend>
  <!-- Tests and benchmarks use the sim's objects and MuJoCo captures (ground truth for scoring only). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
