# Tests of the perturbation injector (issue 10 items 5 and 6): perturb_tests, the DDS-free core (schedule, relay
# policy, injector: executions, firing, restarts, verdicts); perturb_lab_tests, the simulated lab with a schedule
# of every kind in lockstep (DDS domain 35, ursim port_base 1800; holds the CTest lock sim_lab).
pbd_add_gtest(perturb_tests SOURCES test_schedule.cpp test_relay.cpp test_injector.cpp LIBS pbd::perturb LABELS perturb)
target_compile_definitions(perturb_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pbd_add_gtest(perturb_lab_tests SOURCES test_perturb_lab.cpp
  LIBS pbd::components_builtin pbd::runtime pbd::idl LABELS perturb PROPERTIES RESOURCE_LOCK sim_lab)
target_compile_definitions(perturb_lab_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# `pbd recovery` refuses bad arguments (usage, exit 2) and names a missing schedule (exit 1) before starting anything.
add_test(NAME perturb_recovery_bad_domain COMMAND $<TARGET_FILE:pbd> recovery --domain x)
add_test(NAME perturb_recovery_missing_schedule COMMAND $<TARGET_FILE:pbd> recovery --schedule /nonexistent/schedule.yaml)
set_tests_properties(perturb_recovery_bad_domain PROPERTIES LABELS perturb WILL_FAIL TRUE)
set_tests_properties(perturb_recovery_missing_schedule PROPERTIES LABELS perturb
  PASS_REGULAR_EXPRESSION "/nonexistent/schedule.yaml: no such schedule file")
