cmake_minimum_required(VERSION 3.8)
project(nav2_msgs)
# Only the three actions amrdock serves or calls, verbatim from Nav2 Jazzy 1.3.13. Drop this package
# when a real nav2_msgs is on the path (two copies of one .so on LD_LIBRARY_PATH is undefined).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "action/NavigateToPose.action"
  "action/DockRobot.action"
  "action/UndockRobot.action"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
