# pbd::bag (label bag): the MCAP layout of DDS recordings, without a participant. The recorder, player
# and `pbd bag` tests join this folder.
pbd_add_gtest(bag_tests SOURCES test_conventions.cpp LIBS pbd::bag LABELS bag)
# The player's scheduling core on a fake clock (no participant).
pbd_add_gtest(bag_player_core_tests SOURCES test_player.cpp LIBS pbd::bag pbd::idl LABELS bag)
# The player through DDS (domains 1..5): instances, QoS, the replay clock, command topics, damaged files.
pbd_add_gtest(bag_player_dds_tests SOURCES test_player_dds.cpp LIBS pbd::bag pbd::idl pbd::runtime LABELS bag)
