cmake_minimum_required(VERSION 3.8)
project(regrasp_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Grasp.msg"
  "msg/HandoverPlan.msg"
  "msg/ModelingResult.msg"
  "msg/ModelingStatus.msg"
  "msg/ObservationGraph.msg"
  "msg/ViewPoint.msg"
  "srv/AddView.srv"
  "srv/Capture.srv"
  "srv/CheckFinish.srv"
  "srv/CommitGrasp.srv"
  "srv/Gripper.srv"
  "srv/PlanNextGrasp.srv"
  "srv/PlanViews.srv"
  "srv/ResetModel.srv"
  "srv/RenderObserver.srv"
  "srv/ResetSim.srv"
  "srv/SaveModel.srv"
  "srv/StartModeling.srv"
  "action/ExecuteTrajectory.action"
  DEPENDENCIES std_msgs geometry_msgs sensor_msgs trajectory_msgs
)

if(BUILD_TESTING)
  # The round trip over DDS and the setup script's checks (pytest; colcon test runs them).
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(interfaces_roundtrip test/test_interfaces_roundtrip.py TIMEOUT 300)
  ament_add_pytest_test(setup_script test/test_setup_script.py TIMEOUT 900)
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
