# tf2_msgs/msg/TFMessage only: the pip wheels of ROS 2 Jazzy this workspace
# installs have no tf2_msgs, and /tf and /tf_static must carry exactly this
# type for RViz, Foxglove and tf2 listeners. The definition is ROS 2
# geometry2's (BSD-3-Clause), unchanged, so the type hash is the same. On a
# full ROS 2 install this overlay shadows the system's identical package
# (colcon warns; add a COLCON_IGNORE file here to use the system's).
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
