<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>regrasp_common</name>
  <version>0.1.0</version>
  <description>What every regrasp node shares: the TALOS robot description and its constants, the Pinocchio robot model and IK, rigid transforms and quaternions, the PointCloud2 codec and the model-quality metrics.</description>
  <maintainer email="regrasp@example.org">regrasp developers</maintainer>
  <license>Apache-2.0</license>

  <!-- conversions.py only (the rest is ROS-free): -->
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- Not in rosdep: installed from PyPI by scripts/setup.sh (scripts/requirements/python.txt):
       pin, example-robot-data, open3d (the metrics' point-to-mesh distances), trimesh (the
       links' mesh hulls, core/urdf_geometry.py). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
