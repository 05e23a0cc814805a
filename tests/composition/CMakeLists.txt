# Composition loader/validator, supervisor state machine, launcher end to end. DDS domains 150..179
# (151: launch_e2e.yaml, 152: inspect_e2e.yaml, 153: launch_deps_e2e.sh, 154: launch_ends_e2e.sh).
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

# End to end through the `pbd` program (needs the example components built in).
if(TARGET pbd AND TARGET pbd_components_examples)
  set(_wd "${CMAKE_CURRENT_BINARY_DIR}/e2e")
  file(MAKE_DIRECTORY "${_wd}")
  add_test(NAME composition_launch_e2e
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/launch_e2e.sh $<TARGET_FILE:pbd> ${CMAKE_CURRENT_SOURCE_DIR}/launch_e2e.yaml
           WORKING_DIRECTORY "${_wd}")
  set_tests_properties(composition_launch_e2e PROPERTIES LABELS "composition;e2e" TIMEOUT 60)
  add_test(NAME composition_launch_deps_e2e
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/launch_deps_e2e.sh $<TARGET_FILE:pbd>
           WORKING_DIRECTORY "${_wd}")
  set_tests_properties(composition_launch_deps_e2e PROPERTIES LABELS "composition;e2e" TIMEOUT 60)
  add_test(NAME composition_launch_ends_e2e
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/launch_ends_e2e.sh $<TARGET_FILE:pbd>
           WORKING_DIRECTORY "${_wd}")
  set_tests_properties(composition_launch_ends_e2e PROPERTIES LABELS "composition;e2e" TIMEOUT 60)
  add_test(NAME composition_inspect_e2e
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/inspect_e2e.sh $<TARGET_FILE:pbd> ${CMAKE_CURRENT_SOURCE_DIR}/inspect_e2e.yaml
           WORKING_DIRECTORY "${_wd}")
  set_tests_properties(composition_inspect_e2e PROPERTIES LABELS "composition;e2e" TIMEOUT 90)
  add_test(NAME composition_validate_demo COMMAND $<TARGET_FILE:pbd> validate ${PROJECT_SOURCE_DIR}/config/compositions/demo.yaml)
  add_test(NAME composition_validate_examples
           COMMAND bash -c "for f in ${PROJECT_SOURCE_DIR}/config/compositions/*.yaml; do $<TARGET_FILE:pbd> validate $f || exit 1; done")
  add_test(NAME composition_validate_refuses COMMAND $<TARGET_FILE:pbd> validate ${CMAKE_CURRENT_SOURCE_DIR}/bad/several_errors.yaml)
  set_tests_properties(composition_validate_refuses PROPERTIES WILL_FAIL TRUE)
  # docs/components.md is generated from the ComponentSpecs: it must not drift.
  add_test(NAME composition_components_doc
           COMMAND $<TARGET_FILE:pbd> components --check ${PROJECT_SOURCE_DIR}/docs/components.md)
  set_tests_properties(composition_validate_demo composition_validate_examples composition_validate_refuses
                       composition_components_doc PROPERTIES LABELS composition)
endif()
