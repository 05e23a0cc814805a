# pbd::bag (label bag). bag_tests: the MCAP layout of DDS recordings and the recorder's core, without a
# participant. bag_recorder_tests: the recorder on DDS (domains 11–14). bag_cli_tests: `pbd record` and `pbd bag`
# end to end, Foxglove's omgidl decoder and @mcap/core on the files (domains 15–16; npm packages from the
# fixture mcap_npm_install of tests/mcap). The player's tests join this folder.
pbd_add_gtest(bag_tests SOURCES test_conventions.cpp test_recorder_core.cpp test_sim_lab_record.cpp LIBS pbd::bag pbd::components_builtin LABELS bag)
target_compile_definitions(bag_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pbd_add_gtest(bag_recorder_tests SOURCES test_recorder_dds.cpp LIBS pbd::bag LABELS bag PROPERTIES TIMEOUT 120)
pbd_add_gtest(bag_cli_tests SOURCES test_bag_cli.cpp LIBS pbd::bag pbd::idl_introspect LABELS bag
              PROPERTIES FIXTURES_REQUIRED mcap_npm TIMEOUT 120)
add_dependencies(bag_cli_tests pbd)
target_compile_definitions(bag_cli_tests PRIVATE PBD_CLI="$<TARGET_FILE:pbd>"
                           PBD_MCAP_NODE_DIR="${CMAKE_BINARY_DIR}/tests/mcap/node")
# The player's scheduling core on a fake clock (no participant).
pbd_add_gtest(bag_player_core_tests SOURCES test_player.cpp LIBS pbd::bag pbd::idl LABELS bag)
# The player through DDS (domains 1..5, 8; the mcap_player component): instances, QoS, the replay clock, command topics, damaged files.
pbd_add_gtest(bag_player_dds_tests SOURCES test_player_dds.cpp
  LIBS pbd::bag pbd::idl pbd::runtime pbd::components_builtin LABELS bag)
# Item 5 (deterministic debugging): the simulated lab recorded, replayed into the executor's core (exact) and into
# a fresh executor through DDS (domains 6, 7; ursim port_base 1600).
if(TARGET pbd::components_builtin AND TARGET pbd::lab_msgs)
  pbd_add_gtest(bag_player_lab_tests SOURCES test_player_lab.cpp
    LIBS pbd::bag pbd::idl pbd::runtime pbd::executor pbd::lab_msgs pbd::components_builtin LABELS bag)
  target_compile_definitions(bag_player_lab_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
