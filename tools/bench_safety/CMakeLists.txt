# pbd_bench_safety: per-frame processing time of the safety monitor core at 640x480 (not a test).
if(NOT PBD_BUILD_BENCHMARKS)
  return()
endif()
add_executable(pbd_bench_safety bench_safety.cpp)
target_link_libraries(pbd_bench_safety PRIVATE pbd::safety pbd::scene pbd::warnings)
target_compile_options(pbd_bench_safety PRIVATE -O3)
