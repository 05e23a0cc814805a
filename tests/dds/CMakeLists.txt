# DDS-level tests: raw topics and discovery (pbd::raw), foreign DDS peers, large frames. DDS domains 60..89
# (60..63: raw topics, 64: QoS profiles, 65: heartbeats of two compositions, 66..69: Cyclone DDS interop, 70..79: large frames).
if(NOT TARGET pbd::runtime)
  return()
endif()
pbd_add_gtest(dds_tests
  SOURCES test_raw.cpp test_qos_profiles.cpp test_heartbeat.cpp test_cyclone.cpp test_large.cpp
  LIBS pbd::runtime pbd::components_builtin pbd::examples_data
  LABELS dds)
# test_qos_profiles.cpp checks the validator's internal QoS reader (composition/src/qos_profiles.hpp).
target_include_directories(dds_tests PRIVATE ${PROJECT_SOURCE_DIR}/composition/src)
target_compile_definitions(dds_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Cyclone DDS interop (optional): a C program whose types Cyclone's idlc generates at build time from the
# project's own idl/Example.idl (nothing generated is committed). Without cyclonedds-dev and idlc
# (cyclonedds-tools) the tests that need it skip with the reason.
find_package(CycloneDDS QUIET CONFIG)
find_program(PBD_IDLC idlc)
if(CycloneDDS_FOUND AND PBD_IDLC)
  enable_language(C)   # the peer is a C program, as a Cyclone user writes one
  set(_cyc_gen ${CMAKE_CURRENT_BINARY_DIR}/cyclone_gen)
  add_custom_command(OUTPUT ${_cyc_gen}/Example.c ${_cyc_gen}/Example.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_cyc_gen}
    COMMAND ${PBD_IDLC} -Wno-implicit-extensibility -o ${_cyc_gen} ${PROJECT_SOURCE_DIR}/idl/Example.idl
    DEPENDS ${PROJECT_SOURCE_DIR}/idl/Example.idl
    COMMENT "Cyclone idlc: idl/Example.idl")
  add_executable(pbd_cyclone_peer cyclone/peer.c ${_cyc_gen}/Example.c)
  target_include_directories(pbd_cyclone_peer PRIVATE ${_cyc_gen})
  target_link_libraries(pbd_cyclone_peer PRIVATE CycloneDDS::ddsc)
  add_dependencies(dds_tests pbd_cyclone_peer)
  target_compile_definitions(dds_tests PRIVATE PBD_CYCLONE_PEER="$<TARGET_FILE:pbd_cyclone_peer>")
else()
  target_compile_definitions(dds_tests PRIVATE PBD_CYCLONE_PEER="")
  message(STATUS "Cyclone DDS (cyclonedds-dev + idlc) not found: the Cyclone interop tests will be skipped")
endif()
