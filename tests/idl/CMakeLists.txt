# Tests of the topic contract (idl/) and of the introspection library (idl/introspect/). No DDS participant.
if(NOT TARGET pbd_idl OR NOT TARGET pbd_idl_introspect)
  return()
endif()
pbd_add_gtest(idl_tests
  SOURCES generated_types_test.cpp introspect_test.cpp
  LIBS pbd::idl pbd::idl_introspect
  LABELS idl)
target_compile_definitions(idl_tests PRIVATE PBD_IDL_SOURCE_DIR="${PBD_IDL_SOURCE_DIR}")
