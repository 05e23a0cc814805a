# Tests of pbd::preprocessor (the preprocessor's DDS-free core).
file(GLOB PBD_PREPROCESSOR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_PREPROCESSOR_TEST_SOURCES)
pbd_add_gtest(preprocessor_tests SOURCES ${PBD_PREPROCESSOR_TEST_SOURCES} LIBS pbd::preprocessor LABELS preprocessor)
