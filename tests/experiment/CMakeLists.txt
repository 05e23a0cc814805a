# The experiment library's tests (issue 12): every tests/experiment/test_*.cpp goes into experiment_tests.
file(GLOB PBD_EXPERIMENT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_EXPERIMENT_TEST_SOURCES)
pbd_add_gtest(experiment_tests SOURCES ${PBD_EXPERIMENT_TEST_SOURCES} LIBS pbd::experiment LABELS experiment)
target_compile_definitions(experiment_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(TARGET pbd)
  target_compile_definitions(experiment_tests PRIVATE PBD_CLI="$<TARGET_FILE:pbd>")
  add_dependencies(experiment_tests pbd)
endif()
