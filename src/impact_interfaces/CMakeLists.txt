cmake_minimum_required(VERSION 3.16)
project(impact_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ContactState.msg"
  "msg/ImpactControllerState.msg"
  "srv/PlanImpact.srv"
  "srv/ResetSimulation.srv"
  "srv/RunSimulation.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs sensor_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# Drop the include folders of the wheels' build host from the imported targets
# (the repository's cmake/wheel_include_dirs.cmake says why).
include("${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/wheel_include_dirs.cmake")
