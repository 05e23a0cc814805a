# pbd_bench_record: the MCAP recorder (`pbd record`) under the lab's load — 500 Hz robot/state, 30 Hz 614 KB
# depth frames and the simulated lab's other topics — per compression: MB/s, CPU, drops, open/seek times
# (docs/benchmarks.md). A program that prints figures, built only with -DPBD_BUILD_BENCHMARKS=ON.
if(NOT PBD_BUILD_BENCHMARKS OR NOT PBD_WITH_FRAMEWORK)
  return()
endif()
add_executable(pbd_bench_record main.cpp)
target_link_libraries(pbd_bench_record PRIVATE pbd::bag pbd::warnings)
add_dependencies(pbd_bench_record pbd)
target_compile_definitions(pbd_bench_record PRIVATE PBD_CLI_DEFAULT="$<TARGET_FILE:pbd>")
