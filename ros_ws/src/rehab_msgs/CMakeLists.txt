cmake_minimum_required(VERSION 3.16)
project(rehab_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/EffortCommand.msg"
  "msg/Reference.msg"
  "msg/PstilState.msg"
  "msg/ControlMode.msg"
  "msg/ExercisePlan.msg"
  "msg/SafetyStatus.msg"
  "msg/InteractionState.msg"
  "msg/PatientProfile.msg"
  "srv/StopReset.srv"
  "srv/ClaimCommand.srv"
  "srv/StartExercise.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
