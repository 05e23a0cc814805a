# The component runtime: component API, registry and plugins, process host (pbd_runtime), plus the
# composition loader/validator/launcher sources other parts add to composition/src/.
file(GLOB PBD_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# The embedded default composition (`pbd launch` without a file, `tools/run`) is config/compositions/sim_lab.yaml
# itself: the simulated lab, the main job.
set(PBD_DEMO_COMPOSITION ${PROJECT_SOURCE_DIR}/config/compositions/sim_lab.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PBD_DEMO_COMPOSITION})
file(READ ${PBD_DEMO_COMPOSITION} PBD_DEMO_TEXT)
set(PBD_DEMO_NAME sim_lab)
configure_file(src/composition_demo.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/composition_demo.cpp @ONLY)
add_library(pbd_runtime SHARED ${PBD_RUNTIME_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/generated/composition_demo.cpp)
add_library(pbd::runtime ALIAS pbd_runtime)
set_target_properties(pbd_runtime PROPERTIES EXPORT_NAME runtime OUTPUT_NAME pbd_runtime)
target_include_directories(pbd_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(pbd_runtime
  PUBLIC pbd::idl fastrtps fastcdr Threads::Threads
  PRIVATE pbd::idl_introspect yaml-cpp tinyxml2::tinyxml2 OpenSSL::Crypto ${CMAKE_DL_LIBS} pbd::warnings)
target_compile_features(pbd_runtime PUBLIC cxx_std_17)
# Where the runtime finds the default QoS profiles when a composition names none (build tree / install).
target_compile_definitions(pbd_runtime PRIVATE
  PBD_SOURCE_QOS_FILE="${PROJECT_SOURCE_DIR}/config/qos/pbdds.xml")
pbd_export(pbd_runtime)
install(DIRECTORY include/pbd DESTINATION include)

# Built-in components: every component library adds itself with
#   target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_components_x>")
# so that its PBD_REGISTER_COMPONENT objects are never dropped by the linker. Link this target into
# programs only (the `pbd` CLI, tests), never into a shared library.
add_library(pbd_components_builtin INTERFACE)
add_library(pbd::components_builtin ALIAS pbd_components_builtin)
target_link_libraries(pbd_components_builtin INTERFACE pbd::runtime)
