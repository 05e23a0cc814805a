# pbd::mcap — an MCAP writer/reader from the public specification (https://mcap.dev/spec), free of DDS; builds
# with -DPBD_WITH_FRAMEWORK=OFF. Chunk compression: zstd (Debian libzstd-dev) and lz4 (liblz4-dev), both found
# with pkg-config; a missing one stops configuration naming the package (tools/setup installs both).
pkg_check_modules(ZSTD QUIET IMPORTED_TARGET libzstd)
if(NOT ZSTD_FOUND)
  pbd_missing("zstd (MCAP chunk compression)" libzstd-dev)
endif()
pkg_check_modules(LZ4 QUIET IMPORTED_TARGET liblz4)
if(NOT LZ4_FOUND)
  pbd_missing("lz4 (MCAP chunk compression)" liblz4-dev)
endif()

add_library(pbd_mcap SHARED src/format.cpp src/writer.cpp src/reader.cpp)
add_library(pbd::mcap ALIAS pbd_mcap)
set_target_properties(pbd_mcap PROPERTIES EXPORT_NAME mcap OUTPUT_NAME pbd_mcap)
target_include_directories(pbd_mcap PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_mcap PRIVATE PkgConfig::ZSTD PkgConfig::LZ4 pbd::warnings)
target_compile_features(pbd_mcap PUBLIC cxx_std_17)
pbd_export(pbd_mcap)
install(FILES include/pbd/mcap/mcap.hpp DESTINATION include/pbd/mcap)
