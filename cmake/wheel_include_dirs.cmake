# Included at the end of the workspace's interface packages' CMakeLists (impact_interfaces,
# tf2_msgs). The PyPI ROS 2 wheels export CMake targets whose INTERFACE_INCLUDE_DIRECTORIES
# name folders of the machine the wheels were built on (e.g. /opt/python/cp311-cp311/include/).
# CMake's generate step rejects targets that name missing folders, so drop those entries.
# On a system ROS install every listed folder exists and nothing changes.
get_property(_wheel_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _wheel_imported)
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
