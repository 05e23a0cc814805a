# An out-of-tree component plugin, built by the integration test at test time against the pbdds BUILD
# tree:  cmake -S tests/integration/plugin_project -B TMP -Dpbdds_DIR=<pbdds build dir> && cmake --build TMP
# It provides `itest_plugin_source`, a component type of its own that publishes exactly what
# example_source publishes (same topic, type, QoS and deterministic content: it links the exported
# pbd::examples_data instead of re-implementing the formula), so that example_sink's checks pass
# unchanged when a composition swaps the source for this plugin.
cmake_minimum_required(VERSION 3.22)
project(pbd_itest_plugin LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

find_package(pbdds CONFIG REQUIRED)

add_library(itest_plugin_source MODULE plugin_source.cpp)
target_link_libraries(itest_plugin_source PRIVATE pbd::runtime pbd::examples_data)
target_compile_options(itest_plugin_source PRIVATE -Wall -Wextra -Wpedantic -Wshadow)
set_target_properties(itest_plugin_source PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}"
  BUILD_RPATH "$<TARGET_FILE_DIR:pbd::runtime>")
