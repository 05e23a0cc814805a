# DDS-level tests: raw topics and discovery (pbd::raw), foreign DDS peers, large frames. DDS domains 60..89
# (60..63: raw topics, 64: QoS profiles, 65: heartbeats of two compositions).
if(NOT TARGET pbd::runtime)
  return()
endif()
pbd_add_gtest(dds_tests
  SOURCES test_raw.cpp test_qos_profiles.cpp test_heartbeat.cpp
  LIBS pbd::runtime pbd::components_builtin
  LABELS dds)
# test_qos_profiles.cpp checks the validator's internal QoS reader (composition/src/qos_profiles.hpp).
target_include_directories(dds_tests PRIVATE ${PROJECT_SOURCE_DIR}/composition/src)
target_compile_definitions(dds_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

