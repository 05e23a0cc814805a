# The simulated lab's own components (simulation only): `scripted_teacher` (a scripted person teaching the simulated
# arm through sim/hand) and `lab_runner` (runs the learned motion from new start poses and writes the report).
# Built into pbd::components_builtin with the framework.
if(NOT PBD_WITH_FRAMEWORK)
  return()
endif()
add_library(pbd_simlab_components STATIC src/scripted_teacher.cpp src/lab_runner.cpp src/demo_player.cpp)
target_link_libraries(pbd_simlab_components PUBLIC pbd::runtime pbd::lab_msgs pbd::ur_kinematics pbd::seds PRIVATE pbd::warnings)
target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_simlab_components>")
