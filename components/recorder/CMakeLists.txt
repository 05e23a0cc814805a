# pbd::recorder — the demo recorder's DDS-free core (segmentation, checks, dataset files). The `demo_recorder`
# component (the DDS adapter on robot/state, recorder/control, demos/raw) is built only with the framework.
add_library(pbd_recorder SHARED src/demo_recorder.cpp)
add_library(pbd::recorder ALIAS pbd_recorder)
set_target_properties(pbd_recorder PROPERTIES EXPORT_NAME recorder OUTPUT_NAME pbd_recorder)
target_include_directories(pbd_recorder PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_recorder PUBLIC pbd::seds PRIVATE pbd::warnings)
target_compile_features(pbd_recorder PUBLIC cxx_std_17)
pbd_export(pbd_recorder)
install(FILES include/pbd/recorder/demo_recorder.hpp include/pbd/recorder/segmentation_params.hpp DESTINATION include/pbd/recorder)

# The `demo_recorder` component (DDS adapter), built into pbd::components_builtin with the framework.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_demo_recorder_component STATIC src/demo_recorder_component.cpp)
  target_link_libraries(pbd_demo_recorder_component PUBLIC pbd::runtime pbd::lab_msgs PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_demo_recorder_component>")
endif()
