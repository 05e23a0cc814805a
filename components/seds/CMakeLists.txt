# pbd::seds — the learning core (demonstration I/O, preprocessing, GMM, SEDS, DS, metrics, model files).
# No DDS dependency. Sources are picked up from src/ (one translation unit per module).
file(GLOB PBD_SEDS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(pbd_seds SHARED ${PBD_SEDS_SOURCES})
add_library(pbd::seds ALIAS pbd_seds)
set_target_properties(pbd_seds PROPERTIES EXPORT_NAME seds OUTPUT_NAME pbd_seds)
target_include_directories(pbd_seds PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pbd_seds PUBLIC Eigen3::Eigen PRIVATE PkgConfig::NLOPT yaml-cpp PkgConfig::MATIO PkgConfig::CAIRO Threads::Threads pbd::warnings)
if(PBD_WITH_IPOPT)
  target_link_libraries(pbd_seds PRIVATE PkgConfig::IPOPT)
  target_compile_definitions(pbd_seds PUBLIC PBD_WITH_IPOPT=1)
endif()
target_compile_options(pbd_seds PRIVATE -O3)
pbd_export(pbd_seds)
