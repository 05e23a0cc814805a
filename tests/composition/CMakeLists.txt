# Composition loader/validator, supervisor state machine, launcher end to end. DDS domains 150..179.
if(NOT TARGET pbd::runtime)
  return()
endif()
pbd_add_gtest(composition_tests
  SOURCES test_loader.cpp test_supervisor.cpp
  LIBS pbd::runtime
  LABELS composition)
target_compile_definitions(composition_tests PRIVATE
  PBD_COMPOSITION_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
