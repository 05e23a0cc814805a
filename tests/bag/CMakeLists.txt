# pbd::bag (label bag): the MCAP layout of DDS recordings, without a participant. The recorder, player
# and `pbd bag` tests join this folder.
pbd_add_gtest(bag_tests SOURCES test_conventions.cpp LIBS pbd::bag LABELS bag)
# The player's scheduling core on a fake clock (no participant).
pbd_add_gtest(bag_player_core_tests SOURCES test_player.cpp LIBS pbd::bag pbd::idl LABELS bag)
