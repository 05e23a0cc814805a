# Integration tests: compositions run through the real `pbd` program (one process, several processes,
# two network namespaces, an out-of-tree plugin) and fault tests (kill/restart, late joiner, failure exit).
# One GoogleTest executable; the tests drive `pbd` as child processes (they link only pbd::examples_data).
# Domains 180..229 (tests/README.md). Namespace tests need root and are serialised (RESOURCE_LOCK netns).
if(NOT PBD_WITH_FRAMEWORK)
  return()
endif()

add_executable(integration_tests
  support/harness.cpp
  support/composition_run.cpp
  test_same_data.cpp
  test_frames.cpp
  test_faults.cpp
  test_isolation.cpp
  test_sim_lab.cpp)
target_include_directories(integration_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
# pbd::examples_data: the expected digest of the example stream (same formula as example_source).
target_link_libraries(integration_tests PRIVATE pbd::examples_data GTest::gtest GTest::gtest_main yaml-cpp Threads::Threads
                      pbd::warnings)
target_compile_definitions(integration_tests PRIVATE
  PBD_ITEST_PBD_CLI="$<TARGET_FILE:pbd>"
  PBD_ITEST_BUILD_DIR="${CMAKE_BINARY_DIR}"
  PBD_ITEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  PBD_ITEST_CMAKE="${CMAKE_COMMAND}"
  PBD_ITEST_CXX="${CMAKE_CXX_COMPILER}"
  PBD_ITEST_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  PBD_ITEST_TEST_PLUGIN="$<TARGET_FILE:pbd_test_plugin>")
# The tests run `pbd` (and the plugin project links the exported runtime and example data): build them first.
add_dependencies(integration_tests pbd)
add_dependencies(integration_tests pbd_test_plugin)   # tests/runtime: the recovery tests load it
foreach(_t pbd_runtime pbd_idl pbd_examples_data)
  if(TARGET ${_t})
    add_dependencies(integration_tests ${_t})
  endif()
endforeach()

# Network-namespace tests (suite names starting with Netns) hold the `netns` lock; the simulated-lab runs
# (test_sim_lab.cpp) also hold `sim_lab`, the lock of every lockstep lab test (never two labs at once under -j2);
# the others run freely.
gtest_discover_tests(integration_tests
  TEST_FILTER "Netns*"
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RESOURCE_LOCK netns TIMEOUT 150)
gtest_discover_tests(integration_tests
  TEST_FILTER "SimLabLaunch*"
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RESOURCE_LOCK sim_lab TIMEOUT 180)
gtest_discover_tests(integration_tests
  TEST_FILTER "*-Netns*:SimLabLaunch*"
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS "integration" TIMEOUT 180)
# Two locks on one discovered test: a list does not survive gtest_discover_tests' PROPERTIES, so it is set after
# the discovered tests are included (TEST_INCLUDE_FILES run in order).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/sim_lab_locks.cmake
  "set_tests_properties(NetnsSimLab.SameFileWithMachineRunsTheLabAcrossTwoMachinesInLockstep PROPERTIES RESOURCE_LOCK \"netns;sim_lab\")\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/sim_lab_locks.cmake)
