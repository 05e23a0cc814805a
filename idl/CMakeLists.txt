# The DDS topic contract (see README.md): OMG IDL files -> fastddsgen -> library pbd::idl.
# Everything generated lives in the build tree (${CMAKE_CURRENT_BINARY_DIR}/gen), never in git.
#
#   pbd::idl            generated types + PubSubTypes, <pbd/topic_traits.hpp>, pbd::idl::idl_text()
#   pbd::idl_introspect DDS-free IDL parser and CDR decoder (idl/introspect/)

find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_program(PBD_FASTDDSGEN fastddsgen REQUIRED)

# One file per area. Order does not matter (includes are resolved by the scanner).
set(PBD_IDL_FILES
  Common.idl
  Robot.idl
  Demonstration.idl
  Training.idl
  Execution.idl
  Sensing.idl
  Example.idl
  System.idl
  Simulation.idl
  Recording.idl
)
list(TRANSFORM PBD_IDL_FILES PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/" OUTPUT_VARIABLE _pbd_idl_abs)

set(_gen_root "${CMAKE_CURRENT_BINARY_DIR}/gen")
set(_gen_msg "${_gen_root}/pbd/msg")
file(MAKE_DIRECTORY "${_gen_msg}")

# --- configure step: scan the IDL files, write topic_traits.hpp, all.hpp and idl_texts.cpp -------------
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/PbdIdlScan.cmake)
pbd_idl_scan(FILES ${_pbd_idl_abs} OUT_DIR "${_gen_root}" TYPES_VAR PBD_IDL_TOPIC_TYPES)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_pbd_idl_abs}
             ${CMAKE_CURRENT_SOURCE_DIR}/cmake/PbdIdlScan.cmake)
set(PBD_IDL_TOPIC_TYPES ${PBD_IDL_TOPIC_TYPES} CACHE INTERNAL "IDL topic types (pbd::msg::X)")
set(PBD_IDL_SOURCE_FILES ${_pbd_idl_abs} CACHE INTERNAL "IDL source files of the topic contract")
set(PBD_IDL_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}" CACHE INTERNAL "idl/ source folder")

# --- build step: ONE fastddsgen call for all files (the JVM start is ~1 s) ------------------------------
set(_gen_sources "")
set(_gen_headers "")
foreach(_idl ${PBD_IDL_FILES})
  get_filename_component(_base ${_idl} NAME_WE)
  list(APPEND _gen_sources "${_gen_msg}/${_base}.cxx" "${_gen_msg}/${_base}PubSubTypes.cxx")
  list(APPEND _gen_headers "${_gen_msg}/${_base}.h" "${_gen_msg}/${_base}PubSubTypes.h")
endforeach()
add_custom_command(
  OUTPUT ${_gen_sources} ${_gen_headers}
  COMMAND ${PBD_FASTDDSGEN} -replace -cs -d "${_gen_msg}" ${_pbd_idl_abs}
  DEPENDS ${_pbd_idl_abs}
  WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
  COMMENT "fastddsgen: ${PBD_IDL_FILES}"
  VERBATIM)

add_library(pbd_idl SHARED ${_gen_sources} ${_gen_headers}
            "${_gen_root}/idl_texts.cpp" "${_gen_root}/pbd/topic_traits.hpp" "${_gen_root}/pbd/msg/all.hpp"
            include/pbd/idl/idl_text.hpp)
add_library(pbd::idl ALIAS pbd_idl)
set_target_properties(pbd_idl PROPERTIES EXPORT_NAME idl OUTPUT_NAME pbd_idl)
target_include_directories(pbd_idl PUBLIC
  $<BUILD_INTERFACE:${_gen_root}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_idl PUBLIC fastrtps fastcdr)
target_compile_features(pbd_idl PUBLIC cxx_std_17)
pbd_export(pbd_idl)
install(DIRECTORY "${_gen_root}/pbd" DESTINATION include FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")
install(DIRECTORY include/pbd DESTINATION include)

# --- introspection (no DDS) -----------------------------------------------------------------------------
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/introspect/CMakeLists.txt)
  add_subdirectory(introspect)
endif()
