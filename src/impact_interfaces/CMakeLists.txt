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

# The PyPI ROS 2 wheels export CMake targets whose INTERFACE_INCLUDE_DIRECTORIES name
# folders of the machine the wheels were built on (e.g. /opt/python/cp311-cp311/include/...).
# CMake's generate step rejects targets that name missing folders, so drop those entries.
# On a system ROS install every listed folder exists and nothing changes.
get_property(_impact_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _impact_imported)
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
