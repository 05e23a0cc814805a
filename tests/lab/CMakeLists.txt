# The lab's DDS adapters and the simulated lab (issue 9): IDL conversions, component adapters over DDS, the whole
# teach → learn → run loop in lockstep on the simulated UR10. DDS domains 60..79, 230..232 and 45; ursim port_base 1200..1290 and 1500.
file(GLOB PBD_LAB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_LAB_TEST_SOURCES)
# RESOURCE_LOCK sim_lab: the lockstep labs (sim_lab, replay_lab, sim_lab_joint) never run at the same time under
# ctest -j: two of them at once on two loaded cores stalled the simulator's clock (seen once, 2026-12-15).
pbd_add_gtest(lab_tests SOURCES ${PBD_LAB_TEST_SOURCES}
  LIBS pbd::lab_msgs pbd::components_builtin pbd::runtime LABELS lab PROPERTIES RESOURCE_LOCK sim_lab)
target_compile_definitions(lab_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
