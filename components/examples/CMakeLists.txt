# Example components: example_source / example_sink (framework tests, demos, benchmarks).
add_library(pbd_components_examples STATIC
  src/example_data.cpp src/example_source.cpp src/example_sink.cpp)
add_library(pbd::components_examples ALIAS pbd_components_examples)
target_include_directories(pbd_components_examples PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pbd_components_examples PUBLIC pbd::runtime PRIVATE pbd::warnings)
# Built into every program that links pbd::components_builtin, with all its registrations.
target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_components_examples>")
