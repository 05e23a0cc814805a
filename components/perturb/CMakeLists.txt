# pbd::perturb — the perturbation injector (issue 10 item 5): the schedule, the relay's policy and the injector's
# core (executions, firing, restarts, recovery figures) without DDS; the `perturbation_injector` component (raw relays
# on pbd::raw) built into pbd::components_builtin with the framework.
add_library(pbd_perturb SHARED src/schedule.cpp src/relay.cpp src/injector.cpp)
add_library(pbd::perturb ALIAS pbd_perturb)
set_target_properties(pbd_perturb PROPERTIES EXPORT_NAME perturb OUTPUT_NAME pbd_perturb)
target_include_directories(pbd_perturb PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_perturb PRIVATE yaml-cpp pbd::warnings)
target_compile_features(pbd_perturb PUBLIC cxx_std_17)
pbd_export(pbd_perturb)
install(DIRECTORY include/pbd/perturb DESTINATION include/pbd)

if(PBD_WITH_FRAMEWORK)
  add_library(pbd_perturbation_injector_component STATIC src/perturbation_injector_component.cpp)
  target_link_libraries(pbd_perturbation_injector_component PUBLIC pbd::runtime pbd::perturb pbd::idl PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_perturbation_injector_component>")
endif()
