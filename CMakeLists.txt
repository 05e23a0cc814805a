cmake_minimum_required(VERSION 3.22)
project(pbdds VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(PBD_BUILD_TESTS "Build the GoogleTest suites (run by CTest)" ON)
option(PBD_BUILD_EXAMPLES "Build the example components and plugins" ON)
option(PBD_BUILD_BENCHMARKS "Build the benchmark programs (they print figures; not tests)" OFF)
option(PBD_WITH_IPOPT "Build the Ipopt backend of the SEDS trainer" ON)
option(PBD_WITH_FRAMEWORK "Build the DDS framework (IDL, runtime, components); OFF builds the learning core and its CLI alone" ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(PbdDependencies)
include(PbdHelpers)

# Runtime layout of the build tree: every program in bin/, every library in lib/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
set(CMAKE_BUILD_RPATH "${CMAKE_BINARY_DIR}/lib")
set(CMAKE_INSTALL_RPATH "$ORIGIN/../lib")

# Warnings travel with an INTERFACE target so that every pbdds target gets the same ones.
add_library(pbd_warnings INTERFACE)
add_library(pbd::warnings ALIAS pbd_warnings)
target_compile_options(pbd_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)

if(PBD_WITH_FRAMEWORK)
  add_subdirectory(idl)
  add_subdirectory(composition)
endif()
add_subdirectory(components)
add_subdirectory(tools)

if(PBD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(PbdExport)
