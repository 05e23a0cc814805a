# DDS-level tests: raw topics and discovery (pbd::raw), foreign DDS peers, large frames. DDS domains 60..89
# (60..64: raw topics).
if(NOT TARGET pbd::runtime)
  return()
endif()
pbd_add_gtest(dds_tests
  SOURCES test_raw.cpp
  LIBS pbd::runtime
  LABELS dds)
