# DDS-Security from the composition (issue 14): keystore steps and checks, participants with identities.
# DDS domains 160..164 (tests/README.md).
if(NOT TARGET pbd::runtime)
  return()
endif()
pbd_add_gtest(security_tests
  SOURCES test_security.cpp
  LIBS pbd::runtime
  LABELS security
  PROPERTIES TIMEOUT 60)

# Over two network namespaces through the real `pbd` (pbd keys, pbd launch, pbd echo): root only, `netns` lock.
if(TARGET pbd)
  add_executable(security_netns_tests
    test_security_netns.cpp
    test_security_lab.cpp
    ${PROJECT_SOURCE_DIR}/tests/integration/support/harness.cpp
    ${PROJECT_SOURCE_DIR}/tests/integration/support/composition_run.cpp)
  target_include_directories(security_netns_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration/support)
  target_link_libraries(security_netns_tests PRIVATE pbd::runtime pbd::examples_data GTest::gtest GTest::gtest_main yaml-cpp
                        Threads::Threads pbd::warnings)
  target_compile_definitions(security_netns_tests PRIVATE
    PBD_ITEST_PBD_CLI="$<TARGET_FILE:pbd>"
    PBD_ITEST_BUILD_DIR="${CMAKE_BINARY_DIR}"
    PBD_ITEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}/tests/integration"
    PBD_ITEST_CMAKE="${CMAKE_COMMAND}"
    PBD_ITEST_CXX="${CMAKE_CXX_COMPILER}"
    PBD_ITEST_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
    PBD_ITEST_TEST_PLUGIN=""
    PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(security_netns_tests pbd)
  gtest_discover_tests(security_netns_tests
    TEST_FILTER "Netns*"
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS security RESOURCE_LOCK netns TIMEOUT 120)
  # The simulated lab with security on (one lockstep lab at a time: the `sim_lab` lock).
  gtest_discover_tests(security_netns_tests
    TEST_FILTER "SecuritySimLab*"
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS security RESOURCE_LOCK sim_lab TIMEOUT 200)
endif()
