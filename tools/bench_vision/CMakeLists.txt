# pbd_bench_vision: calibration error and residual vs depth noise, tracking accuracy of the vision demo capture,
# and the ball detector's time per 640x480 frame (not a test).
if(NOT PBD_BUILD_BENCHMARKS)
  return()
endif()
add_executable(pbd_bench_vision bench_vision.cpp)
target_include_directories(pbd_bench_vision PRIVATE ${PROJECT_SOURCE_DIR}/tests/vision)
target_link_libraries(pbd_bench_vision PRIVATE pbd::vision pbd::scene pbd::warnings)
target_compile_options(pbd_bench_vision PRIVATE -O3)
