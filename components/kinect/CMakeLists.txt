# pbd::kinect — the Kinect v1 depth source over libfreenect's asynchronous API (no DDS), and
# pbd_kinect_probe. Built only when libfreenect is installed (Debian libfreenect-dev; fakenect replay
# needs libfreenect-bin); tools/setup installs both.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(FREENECT QUIET IMPORTED_TARGET libfreenect)
endif()
if(NOT FREENECT_FOUND)
  message(STATUS "pbdds: libfreenect not found (apt-get install libfreenect-dev libfreenect-bin): the Kinect source is not built")
  return()
endif()
add_library(pbd_kinect SHARED src/source.cpp)
add_library(pbd::kinect ALIAS pbd_kinect)
set_target_properties(pbd_kinect PROPERTIES EXPORT_NAME kinect OUTPUT_NAME pbd_kinect)
target_include_directories(pbd_kinect PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
find_package(Threads REQUIRED)
target_link_libraries(pbd_kinect PRIVATE PkgConfig::FREENECT pbd::warnings PUBLIC Threads::Threads)
target_compile_features(pbd_kinect PUBLIC cxx_std_17)
pbd_export(pbd_kinect)
install(DIRECTORY include/pbd/kinect DESTINATION include/pbd)

add_executable(pbd_kinect_probe tools/kinect_probe.cpp)
target_link_libraries(pbd_kinect_probe PRIVATE pbd::kinect pbd::warnings)

# Where fakenect's replacement libfreenect lives (for the replay test): <libdir>/fakenect.
find_program(PBD_FAKENECT fakenect)
set(PBD_FAKENECT_LIBDIR "${FREENECT_LIBDIR}/fakenect" CACHE INTERNAL "")

# The `kinect_camera` component (DDS adapter), built into pbd::components_builtin with the framework.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_kinect_camera_component STATIC src/kinect_camera_component.cpp)
  target_link_libraries(pbd_kinect_camera_component PUBLIC pbd::runtime pbd::kinect PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_kinect_camera_component>")
endif()
