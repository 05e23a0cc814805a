# pbd::preprocessor — the preprocessor's DDS-free core (per-demo checks and refusals, pbd::seds preprocessing, the
# TrainingSet message). The `preprocessor` component (demos/raw → demos/processed) is built only with the framework.
add_library(pbd_preprocessor SHARED src/preprocessor.cpp)
add_library(pbd::preprocessor ALIAS pbd_preprocessor)
set_target_properties(pbd_preprocessor PROPERTIES EXPORT_NAME preprocessor OUTPUT_NAME pbd_preprocessor)
target_include_directories(pbd_preprocessor PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_preprocessor PUBLIC pbd::seds PRIVATE pbd::warnings)
target_compile_features(pbd_preprocessor PUBLIC cxx_std_17)
pbd_export(pbd_preprocessor)
install(FILES include/pbd/preprocessor/preprocessor.hpp DESTINATION include/pbd/preprocessor)

# The `preprocessor` component (DDS adapter), built into pbd::components_builtin with the framework.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_preprocessor_component STATIC src/preprocessor_component.cpp)
  target_link_libraries(pbd_preprocessor_component PUBLIC pbd::runtime pbd::lab_msgs PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_preprocessor_component>")
endif()
