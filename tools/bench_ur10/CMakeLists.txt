# pbd_bench_ur10: simulator → ur10_bridge → robot/state → a subscriber → command → bridge → simulator latency
# and the bridge's state-period jitter, both command paths, UR10 (125 Hz) and UR10e (500 Hz). A program that
# prints figures (docs/benchmarks.md), built only with -DPBD_BUILD_BENCHMARKS=ON.
if(NOT PBD_BUILD_BENCHMARKS OR NOT PBD_WITH_FRAMEWORK)
  return()
endif()
if(NOT TARGET pbd_ur10_bridge OR NOT TARGET pbd_ursim_server OR NOT TARGET pbd_ursim_core)
  return()
endif()
add_executable(pbd_bench_ur10 main.cpp)
target_link_libraries(pbd_bench_ur10 PRIVATE pbd::components_builtin pbd::ursim_server pbd::ursim_core
                      pbd::runtime pbd::idl Threads::Threads pbd::warnings)
