# Tests of the UR10 libraries, one folder per library (protocol/, kinematics/, sim/, server/, bridge/).
foreach(_sub protocol kinematics sim server bridge simnode)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_sub}/CMakeLists.txt)
    add_subdirectory(${_sub})
  endif()
endforeach()
