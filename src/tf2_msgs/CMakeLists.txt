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

# As in impact_interfaces: the PyPI ROS 2 wheels export CMake targets whose
# INTERFACE_INCLUDE_DIRECTORIES name folders of the wheels' build host; CMake's generate step
# rejects missing folders, so drop those entries (nothing changes on a system ROS install).
get_property(_tf2_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _tf2_imported)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _kept "${_dir}")
      endif()
    endforeach()
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()
