# pbd::experiment — experiment files (issue 12): the YAML experiment's parsing and validation (every error names
# file, line and key) and its expansion into cells keyed by a hash. DDS-free: only the learning core and yaml-cpp.
add_library(pbd_experiment SHARED src/experiment.cpp src/runner.cpp src/report.cpp src/plots.cpp)
add_library(pbd::experiment ALIAS pbd_experiment)
set_target_properties(pbd_experiment PROPERTIES EXPORT_NAME experiment OUTPUT_NAME pbd_experiment)
target_include_directories(pbd_experiment PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_experiment PUBLIC pbd::seds PRIVATE yaml-cpp PkgConfig::CAIRO pbd::warnings)
target_compile_features(pbd_experiment PUBLIC cxx_std_17)
pbd_export(pbd_experiment)
install(DIRECTORY include/pbd/experiment DESTINATION include/pbd)
