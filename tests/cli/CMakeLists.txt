# End-to-end tests of the `pbd` learning subcommands: CTest runs cli_test.cmake, which drives the built `pbd`
# binary on data that `pbd synth` generates in the test's own folder (no dependency on ../shared).
if(NOT TARGET pbd)
  return()
endif()
set(_cli_script ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cmake)
set(_cli_cases train_eval_plot bad_arguments bad_csv bench_split)
if(PBD_WITH_FRAMEWORK)
  list(APPEND _cli_cases lab_commands)   # pbd run / pbd teach
endif()
foreach(_case ${_cli_cases})
  add_test(NAME cli.${_case}
           COMMAND ${CMAKE_COMMAND} -DPBD=$<TARGET_FILE:pbd> -DCASE=${_case}
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/work_${_case} -P ${_cli_script})
  set_tests_properties(cli.${_case} PROPERTIES LABELS cli TIMEOUT 300)
endforeach()

# The live commands (pbd train --watch, interactive pbd teach through a pseudo-terminal) against components hosted
# in the test over DDS: the real `pbd` binary as a child process. DDS domains 46, 47, 48.
if(PBD_WITH_FRAMEWORK AND TARGET pbd::lab_msgs)
  pbd_add_gtest(cli_live_tests SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_live.cpp
    LIBS pbd::lab_msgs pbd::components_builtin pbd::runtime util LABELS cli)
  target_compile_definitions(cli_live_tests PRIVATE PBD_CLI_PATH="$<TARGET_FILE:pbd>")
  add_dependencies(cli_live_tests pbd)
endif()
