# Tests of pbd::ur10_bridge: the DDS-free core, and the component against the simulated controller over TCP
# (pbd::ursim_server over pbd::ursim_core on 127.0.0.1). DDS domains 80..99.
if(NOT TARGET pbd_ur10_bridge)
  return()
endif()
pbd_add_gtest(ur10_bridge_tests
  SOURCES test_bridge_core.cpp test_bridge_sim.cpp test_ur10_real_composition.cpp
  LIBS pbd::components_builtin pbd::ursim_server pbd::ursim_core pbd::ur_kinematics Threads::Threads
  LABELS ur10)
target_compile_definitions(ur10_bridge_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
