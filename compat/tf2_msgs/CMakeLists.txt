cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# Only the messages of ros2/geometry2's tf2_msgs (jazzy), byte for byte the same
# definitions: the service FrameGraph and the action LookupTransform are left out (nothing
# in this workspace serves them, and the action would need action_msgs' generators).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
