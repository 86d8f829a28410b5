cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

# Only TFMessage, with the upstream definition, so that /tf and /tf_static are the type every
# viewer (RViz, Foxglove) and tf2 listener expects. A system ROS 2 provides the full package;
# scripts/setup.sh skips this one then.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# Drop the include folders of the wheels' build host from the imported targets
# (the repository's cmake/wheel_include_dirs.cmake says why).
include("${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/wheel_include_dirs.cmake")
