<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- Built ONLY where the ROS distribution lacks tf2_msgs (the PyPI-wheel environment);
       scripts/setup.sh leaves this folder out when the underlay has it (/opt/ros/jazzy), so
       the workspace never shadows the real package. Same package name, same message
       definitions as ros2/geometry2 (jazzy), hence the same DDS type name
       (tf2_msgs::msg::dds_::TFMessage_) and the same wire format. -->
  <name>tf2_msgs</name>
  <version>0.36.19</version>
  <description>The TFMessage and TF2Error messages of tf2_msgs (ros2/geometry2, jazzy), for environments whose ROS distribution does not ship them.</description>
  <maintainer email="regrasp@example.org">regrasp developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
