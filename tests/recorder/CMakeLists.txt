# Tests of pbd::recorder (the demo recorder's DDS-free core): segmentation, refusals, dataset files.
file(GLOB PBD_RECORDER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_RECORDER_TEST_SOURCES)
pbd_add_gtest(recorder_tests SOURCES ${PBD_RECORDER_TEST_SOURCES} LIBS pbd::recorder LABELS recorder)
