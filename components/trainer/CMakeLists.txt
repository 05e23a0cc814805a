# pbd::trainer — the trainer's DDS-free core (a job runner around pbd::seds::train_motion on its own thread: progress,
# cancel, durable requests, verification before publishing). The `trainer` component is built only with the framework.
find_package(Threads REQUIRED)
add_library(pbd_trainer SHARED src/trainer.cpp)
add_library(pbd::trainer ALIAS pbd_trainer)
set_target_properties(pbd_trainer PROPERTIES EXPORT_NAME trainer OUTPUT_NAME pbd_trainer)
target_include_directories(pbd_trainer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_trainer PUBLIC pbd::seds Threads::Threads PRIVATE pbd::warnings)
target_compile_features(pbd_trainer PUBLIC cxx_std_17)
pbd_export(pbd_trainer)
install(FILES include/pbd/trainer/trainer.hpp DESTINATION include/pbd/trainer)

# The `trainer` component (DDS adapter), built into pbd::components_builtin with the framework.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_trainer_component STATIC src/trainer_component.cpp)
  target_link_libraries(pbd_trainer_component PUBLIC pbd::runtime pbd::lab_msgs PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_trainer_component>")
endif()
