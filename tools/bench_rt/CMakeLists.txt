# pbd_bench_rt: round trip of the state→command hop (RobotState → TwistCommand) through the component
# runtime and through bare Fast DDS, same process / two processes / two network namespaces. A program that
# prints figures (tools/bench_rt/README.md), built only with -DPBD_BUILD_BENCHMARKS=ON.
if(NOT PBD_BUILD_BENCHMARKS OR NOT PBD_WITH_FRAMEWORK)
  return()
endif()
if(NOT TARGET pbd::runtime OR NOT TARGET pbd::idl)
  message(STATUS "pbd_bench_rt: pbd::runtime or pbd::idl not defined; benchmark not built")
  return()
endif()

add_executable(pbd_bench_rt main.cpp common.cpp bare.cpp components.cpp runtime_side.cpp security_side.cpp)
target_link_libraries(pbd_bench_rt PRIVATE pbd::runtime pbd::idl fastrtps fastcdr Threads::Threads pbd::warnings)

# pbd_bench_loop: a fixed-rate loop of the runtime (ctx().loop) against a bare clock_nanosleep loop in the
# same run: lateness p50/p99/max and overruns (tools/bench_rt/README.md).
add_executable(pbd_bench_loop loop_main.cpp)
target_link_libraries(pbd_bench_loop PRIVATE pbd::runtime pbd::idl Threads::Threads pbd::warnings)
