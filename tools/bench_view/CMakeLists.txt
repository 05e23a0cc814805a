# pbd_bench_view: the live view's forwarding latency (DDS write → WebSocket client) next to a plain DDS reader of
# the same samples (the baseline, same run), alone, beside a client that never reads, and with four clients
# (docs/benchmarks.md). A program that prints figures, built only with -DPBD_BUILD_BENCHMARKS=ON.
if(NOT PBD_BUILD_BENCHMARKS OR NOT PBD_WITH_FRAMEWORK OR NOT TARGET pbd_view)
  return()
endif()
find_package(nlohmann_json 3 REQUIRED)
add_executable(pbd_bench_view main.cpp)
target_include_directories(pbd_bench_view PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_link_libraries(pbd_bench_view PRIVATE pbd::view pbd::idl nlohmann_json::nlohmann_json pbd::warnings)
