# pbd::bag (label bag): the MCAP layout of DDS recordings, without a participant. The recorder, player
# and `pbd bag` tests join this folder.
pbd_add_gtest(bag_tests SOURCES test_conventions.cpp LIBS pbd::bag LABELS bag)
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
