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
