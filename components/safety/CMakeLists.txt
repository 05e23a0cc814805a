# pbd::safety — the Kinect speed-and-separation monitor core: depth -> points, background model, robot
# self-filter, occlusion, distances, the ISO/TS 15066 separation formula, zones, faults. No DDS (the
# safety_monitor component adapter is built on top of it with the framework).
add_library(pbd_safety SHARED src/depth.cpp src/separation.cpp src/monitor.cpp)
add_library(pbd::safety ALIAS pbd_safety)
set_target_properties(pbd_safety PROPERTIES EXPORT_NAME safety OUTPUT_NAME pbd_safety)
target_include_directories(pbd_safety PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_safety PUBLIC pbd::ur_kinematics PRIVATE pbd::warnings)
target_compile_features(pbd_safety PUBLIC cxx_std_17)
target_compile_options(pbd_safety PRIVATE -O3)
pbd_export(pbd_safety)
install(DIRECTORY include/pbd/safety DESTINATION include/pbd)

# The `safety_monitor` component (DDS adapter), built into pbd::components_builtin with the framework.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_safety_monitor_component STATIC src/safety_monitor_component.cpp)
  target_link_libraries(pbd_safety_monitor_component PUBLIC pbd::runtime pbd::safety pbd::scene PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_safety_monitor_component>")
endif()
