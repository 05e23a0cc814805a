# Tests of the `ursim` component: the simulated controller in a composition, closed loops with the ur10_bridge in
# lockstep on the simulator's time, two robots in one composition, the simulated hand, the published clock.
# DDS domains 80..89; controller ports 29999/30001-30004 + port_base 1000..1090.
if(NOT TARGET pbd_ursim_component OR NOT TARGET pbd_ur10_bridge)
  return()
endif()
pbd_add_gtest(ursim_component_tests
  SOURCES test_ursim_component.cpp
  LIBS pbd::components_builtin pbd::ur_kinematics Threads::Threads
  LABELS ur10)
