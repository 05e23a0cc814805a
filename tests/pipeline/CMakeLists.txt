# Teach → learn → run through the DDS-free cores of the recorder, preprocessor, trainer and executor (no DDS).
file(GLOB PBD_PIPELINE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_PIPELINE_TEST_SOURCES)
pbd_add_gtest(pipeline_tests SOURCES ${PBD_PIPELINE_TEST_SOURCES}
  LIBS pbd::recorder pbd::preprocessor pbd::trainer pbd::executor LABELS pipeline)
