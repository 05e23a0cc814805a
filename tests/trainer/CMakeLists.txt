# Tests of pbd::trainer (the trainer's DDS-free core): real fits on small seeded data, and an injected train function
# for cancel, progress while the solver gives no callbacks, and restart recovery.
file(GLOB PBD_TRAINER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT PBD_TRAINER_TEST_SOURCES)
pbd_add_gtest(trainer_tests SOURCES ${PBD_TRAINER_TEST_SOURCES} LIBS pbd::trainer LABELS trainer)
