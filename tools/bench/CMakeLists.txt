# Benchmark programs of the learning core (they print figures with a baseline measured in the same run; they
# are not tests). Built only with -DPBD_BUILD_BENCHMARKS=ON.
if(NOT PBD_BUILD_BENCHMARKS)
  return()
endif()
add_executable(pbd_bench_seds bench_seds.cpp)
target_link_libraries(pbd_bench_seds PRIVATE pbd::seds pbd::warnings)
target_compile_options(pbd_bench_seds PRIVATE -O3)
# Where the shipped real datasets (LAIR, HelloWorld) are looked for by default (--data overrides it).
target_compile_definitions(pbd_bench_seds PRIVATE PBD_DEFAULT_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")

# MCAP writing/reading figures (docs/benchmarks.md, "MCAP recording").
add_executable(pbd_bench_mcap bench_mcap.cpp)
target_link_libraries(pbd_bench_mcap PRIVATE pbd::mcap pbd::warnings)
target_compile_options(pbd_bench_mcap PRIVATE -O3)
