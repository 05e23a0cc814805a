# pbd::scene — synthetic Kinect depth scenes of the workcell (room, robot capsules, walking people) and
# fakenect dump folders (writer and reader). No DDS.
add_library(pbd_scene SHARED src/scene.cpp src/dump.cpp src/background_dump.cpp)
add_library(pbd::scene ALIAS pbd_scene)
set_target_properties(pbd_scene PROPERTIES EXPORT_NAME scene OUTPUT_NAME pbd_scene)
target_include_directories(pbd_scene PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_scene PUBLIC pbd::safety pbd::ur_kinematics PRIVATE pbd::warnings)
target_compile_features(pbd_scene PUBLIC cxx_std_17)
target_compile_options(pbd_scene PRIVATE -O3)
pbd_export(pbd_scene)
install(DIRECTORY include/pbd/scene DESTINATION include/pbd)

# pbd::scene_file — the YAML scene description (`pbd scene`, the scene_camera component). No DDS.
add_library(pbd_scene_file SHARED src/scene_file.cpp)
add_library(pbd::scene_file ALIAS pbd_scene_file)
set_target_properties(pbd_scene_file PROPERTIES EXPORT_NAME scene_file OUTPUT_NAME pbd_scene_file)
target_include_directories(pbd_scene_file PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_scene_file PUBLIC pbd::scene PRIVATE yaml-cpp pbd::warnings)
target_compile_features(pbd_scene_file PUBLIC cxx_std_17)
pbd_export(pbd_scene_file)

# The `scene_camera` component (DDS adapter: renders the scene on the composition's clock), with the framework.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_scene_camera_component STATIC src/scene_camera_component.cpp)
  target_link_libraries(pbd_scene_camera_component PUBLIC pbd::runtime pbd::scene_file PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_scene_camera_component>")
endif()
