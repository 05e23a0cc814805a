# The learning core's tests: every tests/seds/test_*.cpp goes into ONE executable, seds_tests.
# Drop a new test_<module>.cpp here and re-run the build (CONFIGURE_DEPENDS picks it up).
file(GLOB PBD_SEDS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_SEDS_TEST_SOURCES)
pbd_add_gtest(seds_tests SOURCES ${PBD_SEDS_TEST_SOURCES} LIBS pbd::seds PkgConfig::MATIO yaml-cpp LABELS seds)
