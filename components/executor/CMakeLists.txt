# pbd::executor — the DS policy executor's DDS-free core (DsPolicy: state machine, pre-execution check, limiting,
# orientation hold, staleness). The `ds_policy_executor` component (the DDS adapter) is built only with the framework.
add_library(pbd_executor SHARED src/ds_policy.cpp)
add_library(pbd::executor ALIAS pbd_executor)
set_target_properties(pbd_executor PROPERTIES EXPORT_NAME executor OUTPUT_NAME pbd_executor)
target_include_directories(pbd_executor PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_executor PUBLIC pbd::seds pbd::ur_kinematics PRIVATE pbd::warnings)
target_compile_features(pbd_executor PUBLIC cxx_std_17)
target_compile_options(pbd_executor PRIVATE -O2)
pbd_export(pbd_executor)
install(FILES include/pbd/executor/ds_policy.hpp DESTINATION include/pbd/executor)

# The `ds_policy_executor` component (DDS adapter), built into pbd::components_builtin with the framework.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_ds_policy_executor_component STATIC src/ds_policy_executor_component.cpp)
  target_link_libraries(pbd_ds_policy_executor_component PUBLIC pbd::runtime pbd::executor pbd::lab_msgs PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_ds_policy_executor_component>")
endif()
