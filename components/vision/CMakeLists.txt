# pbd::vision — the depth camera's own vision (no DDS): a sphere of known radius found in depth images, the
# camera-to-base calibration from a marker on the arm (pbd calibrate camera), and vision-based demonstration
# capture (a hand-held ball tracked and segmented like the demo recorder). The components
# (vision_demo_capture, hand_scene_camera) are built only with the framework.
add_library(pbd_vision SHARED src/sphere_detector.cpp src/calibration.cpp src/capture.cpp src/hand_scene.cpp src/param_file.cpp
  src/calibration_folder.cpp)
add_library(pbd::vision ALIAS pbd_vision)
set_target_properties(pbd_vision PROPERTIES EXPORT_NAME vision OUTPUT_NAME pbd_vision)
target_include_directories(pbd_vision PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_vision PUBLIC pbd::safety pbd::ur_kinematics pbd::recorder pbd::scene PRIVATE Eigen3::Eigen yaml-cpp pbd::warnings)
target_compile_features(pbd_vision PUBLIC cxx_std_17)
target_compile_options(pbd_vision PRIVATE -O3)
pbd_export(pbd_vision)
install(DIRECTORY include/pbd/vision DESTINATION include/pbd)

if(PBD_WITH_FRAMEWORK AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/vision_demo_capture_component.cpp)
  add_library(pbd_vision_components STATIC src/vision_demo_capture_component.cpp src/hand_scene_camera_component.cpp)
  target_link_libraries(pbd_vision_components PUBLIC pbd::runtime pbd::lab_msgs pbd::vision PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_vision_components>")
endif()
