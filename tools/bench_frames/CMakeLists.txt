# pbd_bench_frames: 614 KB DepthFrames at 30 Hz through `pbd launch` (depth_frame_source → depth_frame_sink) in
# one process, two processes and two network namespaces, reliable and best-effort, Fast DDS default transport
# settings against tuned ones, with a 1 KB frame as the baseline of the same run: frames/s, loss, latency
# p50/p99, CPU (tools/bench_frames/README.md). A program that prints figures, built only with
# -DPBD_BUILD_BENCHMARKS=ON. It drives the real `pbd` with the integration tests' harness (children, network
# namespaces, composition templates: tests/integration/support), compiled in, not copied.
if(NOT PBD_BUILD_BENCHMARKS OR NOT PBD_WITH_FRAMEWORK)
  return()
endif()
set(_itest ${PROJECT_SOURCE_DIR}/tests/integration)
add_executable(pbd_bench_frames main.cpp ${_itest}/support/harness.cpp ${_itest}/support/composition_run.cpp)
target_include_directories(pbd_bench_frames PRIVATE ${_itest}/support)
target_link_libraries(pbd_bench_frames PRIVATE pbd::examples_data yaml-cpp Threads::Threads pbd::warnings)
target_compile_definitions(pbd_bench_frames PRIVATE
  PBD_ITEST_PBD_CLI="$<TARGET_FILE:pbd>"
  PBD_ITEST_BUILD_DIR="${CMAKE_BINARY_DIR}"
  PBD_ITEST_SOURCE_DIR="${_itest}"
  PBD_ITEST_CMAKE="${CMAKE_COMMAND}"
  PBD_BENCH_QOS="${PROJECT_SOURCE_DIR}/config/qos/pbdds.xml")
add_dependencies(pbd_bench_frames pbd)
