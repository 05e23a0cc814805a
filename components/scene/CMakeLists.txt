# pbd::scene — synthetic Kinect depth scenes of the workcell (room, robot capsules, walking people) and
# fakenect dump folders (writer and reader). No DDS.
add_library(pbd_scene SHARED src/scene.cpp src/dump.cpp)
add_library(pbd::scene ALIAS pbd_scene)
set_target_properties(pbd_scene PROPERTIES EXPORT_NAME scene OUTPUT_NAME pbd_scene)
target_include_directories(pbd_scene PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_scene PUBLIC pbd::safety pbd::ur_kinematics PRIVATE pbd::warnings)
target_compile_features(pbd_scene PUBLIC cxx_std_17)
target_compile_options(pbd_scene PRIVATE -O3)
pbd_export(pbd_scene)
install(DIRECTORY include/pbd/scene DESTINATION include/pbd)
