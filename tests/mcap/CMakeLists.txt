# pbd::mcap tests (label mcap). mcap_tests: round trips, truncation, fuzzing, recovery, killed writers,
# allocation-free writing. mcap_conformance_tests: files read by the independent @mcap/core (npm), installed
# into the build tree by the fixture mcap_npm_install from conformance/package.json (pinned versions).
file(GLOB PBD_MCAP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_mcap_*.cpp)
list(REMOVE_ITEM PBD_MCAP_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_mcap_conformance.cpp)
list(SORT PBD_MCAP_TEST_SOURCES)
pbd_add_gtest(mcap_tests SOURCES ${PBD_MCAP_TEST_SOURCES} LIBS pbd::mcap LABELS mcap)

set(_pbd_mcap_node_dir ${CMAKE_CURRENT_BINARY_DIR}/node)
add_test(NAME mcap_npm_install
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/conformance/npm_install.sh ${CMAKE_CURRENT_SOURCE_DIR}/conformance ${_pbd_mcap_node_dir})
set_tests_properties(mcap_npm_install PROPERTIES FIXTURES_SETUP mcap_npm LABELS mcap TIMEOUT 320)
pbd_add_gtest(mcap_conformance_tests SOURCES test_mcap_conformance.cpp LIBS pbd::mcap LABELS mcap
              PROPERTIES FIXTURES_REQUIRED mcap_npm TIMEOUT 120)
target_compile_definitions(mcap_conformance_tests PRIVATE PBD_MCAP_NODE_DIR="${_pbd_mcap_node_dir}")
