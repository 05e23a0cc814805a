# Tests of pbd::executor (the DS policy executor's DDS-free core) in closed loop with a kinematic UR10. The
# allocation counter is the one of the UR10 protocol tests (global operator new replaced in that file).
file(GLOB PBD_EXECUTOR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_EXECUTOR_TEST_SOURCES)
pbd_add_gtest(executor_tests SOURCES ${PBD_EXECUTOR_TEST_SOURCES} ${PROJECT_SOURCE_DIR}/tests/ur10/protocol/alloc_guard.cpp
  LIBS pbd::executor LABELS executor)
