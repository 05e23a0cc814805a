# pbd::idl_introspect — IDL subset parser + CDR decoder, no DDS dependency (powers `pbd echo`, the MCAP tools).
add_library(pbd_idl_introspect SHARED src/parser.cpp src/decode.cpp src/encode.cpp include/pbd/idl/introspect.hpp)
add_library(pbd::idl_introspect ALIAS pbd_idl_introspect)
set_target_properties(pbd_idl_introspect PROPERTIES EXPORT_NAME idl_introspect)
target_include_directories(pbd_idl_introspect PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(pbd_idl_introspect PUBLIC cxx_std_17)
target_link_libraries(pbd_idl_introspect PRIVATE pbd::warnings)
pbd_export(pbd_idl_introspect)
install(DIRECTORY include/pbd DESTINATION include)
