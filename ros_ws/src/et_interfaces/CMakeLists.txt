cmake_minimum_required(VERSION 3.8)
project(et_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AgentStep.msg"
  "msg/CommCost.msg"
  "msg/CommEvent.msg"
  "msg/ForceCommand.msg"
  "msg/EpisodeResult.msg"
  "msg/PayloadBroadcast.msg"
  "msg/StepTick.msg"
  "srv/PeerFields.srv"
  "srv/RequestFields.srv"
  "srv/ResetEpisode.srv"
  "srv/SetGoal.srv"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
