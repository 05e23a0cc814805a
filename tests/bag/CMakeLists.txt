# pbd::bag (label bag): the MCAP layout of DDS recordings, without a participant. The recorder, player
# and `pbd bag` tests join this folder.
pbd_add_gtest(bag_tests SOURCES test_conventions.cpp LIBS pbd::bag LABELS bag)
