cmake_minimum_required(VERSION 3.16)
project(dcsteer_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

file(GLOB _dcsteer_msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg")
list(SORT _dcsteer_msg_files)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_dcsteer_msg_files}
  DEPENDENCIES std_msgs
)

# The PyPI wheels export the include paths of the machine they were built on
# (/opt/python/cp311-cp311/...). CMake refuses imported targets that name
# missing directories, so drop those entries; the generated extension still
# finds this interpreter's Python and numpy headers through FindPython3.
get_directory_property(_dcsteer_imported IMPORTED_TARGETS)
foreach(_target IN LISTS _dcsteer_imported)
  get_target_property(_includes ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_includes)
    set(_existing "")
    foreach(_dir IN LISTS _includes)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _existing "${_dir}")
      endif()
    endforeach()
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_existing}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
