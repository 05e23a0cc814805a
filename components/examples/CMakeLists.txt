# Example components: example_source / example_sink, depth_frame_source / depth_frame_sink (framework
# tests, demos, benchmarks).
if(NOT PBD_WITH_FRAMEWORK)
  return()
endif()
#
# pbd::examples_data (shared, exported): the deterministic sample content and its digest, so that an
# out-of-tree plugin or a test produces and checks exactly what example_source/example_sink do.
add_library(pbd_examples_data SHARED src/example_data.cpp src/depth_frame_data.cpp)
add_library(pbd::examples_data ALIAS pbd_examples_data)
set_target_properties(pbd_examples_data PROPERTIES EXPORT_NAME examples_data OUTPUT_NAME pbd_examples_data)
target_include_directories(pbd_examples_data PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_examples_data PUBLIC pbd::idl PRIVATE pbd::warnings)
target_compile_features(pbd_examples_data PUBLIC cxx_std_17)
pbd_export(pbd_examples_data)
install(FILES include/pbd/examples/example_data.hpp include/pbd/examples/example_qos.hpp
              include/pbd/examples/depth_frame_data.hpp DESTINATION include/pbd/examples)

add_library(pbd_components_examples STATIC src/example_source.cpp src/example_sink.cpp
            src/depth_frame_source.cpp src/depth_frame_sink.cpp)
add_library(pbd::components_examples ALIAS pbd_components_examples)
target_include_directories(pbd_components_examples PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pbd_components_examples PUBLIC pbd::runtime pbd::examples_data PRIVATE pbd::warnings)
# Built into every program that links pbd::components_builtin, with all its registrations.
target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_components_examples>")
