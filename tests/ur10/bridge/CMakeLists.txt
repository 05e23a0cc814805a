# Tests of pbd::ur10_bridge: the DDS-free core, and the component against the simulated controller over TCP
# (pbd::ursim_server over pbd::ursim_core on 127.0.0.1). DDS domains 90..99 and 50..54.
if(NOT TARGET pbd_ur10_bridge)
  return()
endif()
pbd_add_gtest(ur10_bridge_tests
  SOURCES test_bridge_core.cpp test_bridge_sim.cpp test_ur10_real_composition.cpp
  LIBS pbd::components_builtin pbd::ursim_server pbd::ursim_core pbd::ur_kinematics Threads::Threads
  LABELS ur10)
target_compile_definitions(ur10_bridge_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# `pbd robot` end to end (runs the built pbd binary): DDS domains 55..56.
if(TARGET pbd)
  pbd_add_gtest(ur10_robot_cli_tests
    SOURCES test_robot_cli.cpp
    LIBS pbd::components_builtin pbd::ursim_server pbd::ursim_core Threads::Threads
    LABELS ur10)
  target_compile_definitions(ur10_robot_cli_tests PRIVATE PBD_CLI="$<TARGET_FILE:pbd>")
  add_dependencies(ur10_robot_cli_tests pbd)
endif()
