# pbd::ursim_component — the simulated UR controller as a composition component (`ursim`): the controller's TCP
# ports, sim/hand, perturbation pushes, sim/ground_truth and optionally the composition's clock. Framework only.
if(NOT PBD_WITH_FRAMEWORK)
  return()
endif()
add_library(pbd_ursim_component STATIC src/ursim_component.cpp)
add_library(pbd::ursim_component ALIAS pbd_ursim_component)
target_include_directories(pbd_ursim_component PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pbd_ursim_component PUBLIC pbd::runtime pbd::idl pbd::ursim_server pbd::ursim_core pbd::ur10_protocol
                      PRIVATE pbd::warnings)
target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_ursim_component>")
