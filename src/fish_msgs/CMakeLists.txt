cmake_minimum_required(VERSION 3.8)
project(fish_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ServoCommand.msg"
  "msg/GaitState.msg"
  "msg/ControllerState.msg"
  "msg/Depth.msg"
  DEPENDENCIES std_msgs
)

# The graph contract shared by every node: topic names, QoS profiles, joint names and the
# node entry-point helper.
ament_python_install_package(fish_graph)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
