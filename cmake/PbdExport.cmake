# The build tree exports its libraries so that a component plugin can be built outside the main tree:
#   find_package(pbdds CONFIG REQUIRED PATHS <build-dir>)  then  target_link_libraries(x PRIVATE pbd::runtime)
include(CMakePackageConfigHelpers)
get_property(_pbd_exported GLOBAL PROPERTY PBD_EXPORTED_TARGETS)
if(_pbd_exported)
  export(TARGETS ${_pbd_exported} NAMESPACE pbd:: FILE "${CMAKE_BINARY_DIR}/pbddsTargets.cmake")
  install(TARGETS ${_pbd_exported} EXPORT pbddsTargets
          LIBRARY DESTINATION lib ARCHIVE DESTINATION lib RUNTIME DESTINATION bin INCLUDES DESTINATION include)
  install(EXPORT pbddsTargets NAMESPACE pbd:: DESTINATION lib/cmake/pbdds)
endif()
file(WRITE "${CMAKE_BINARY_DIR}/pbddsConfig.cmake"
"include(CMakeFindDependencyMacro)
if(${PBD_WITH_FRAMEWORK})
  find_dependency(fastcdr)
  find_dependency(fastrtps 2.9)
endif()
find_dependency(Threads)
find_dependency(Eigen3 NO_MODULE)
find_dependency(yaml-cpp)
include(\"\${CMAKE_CURRENT_LIST_DIR}/pbddsTargets.cmake\")
")
write_basic_package_version_file("${CMAKE_BINARY_DIR}/pbddsConfigVersion.cmake"
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
