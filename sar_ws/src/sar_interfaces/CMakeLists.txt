cmake_minimum_required(VERSION 3.8)
project(sar_interfaces)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/VictimDetection.msg"
  "msg/RadioLink.msg"
  "msg/RadioGraph.msg"
  "msg/MapAlignment.msg"
  "msg/MapAlignmentArray.msg"
  "msg/ExplorerStatus.msg"
  "msg/MissionStatus.msg"
  "msg/TeamGoal.msg"
  "msg/StepAck.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# The shared grid/message/QoS/parameter helper used by every other package.
ament_python_install_package(sar_common)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
