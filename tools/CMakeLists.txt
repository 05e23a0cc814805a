# The `pbd` command line: tools/pbd/main.cpp, the learning subcommands (pbd/learn/, need only pbd::seds) and
# the framework subcommands (pbd/framework/, need the runtime). One cmd_<name>.cpp per subcommand.
file(GLOB PBD_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pbd/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/pbd/learn/*.cpp)
add_executable(pbd ${PBD_CLI_SOURCES})
target_include_directories(pbd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/pbd)
target_link_libraries(pbd PRIVATE pbd::seds pbd::experiment yaml-cpp pbd::warnings)
if(PBD_WITH_FRAMEWORK)
  file(GLOB PBD_CLI_FRAMEWORK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pbd/framework/*.cpp)
  target_sources(pbd PRIVATE ${PBD_CLI_FRAMEWORK_SOURCES})
  target_compile_definitions(pbd PRIVATE PBD_CLI_FRAMEWORK=1)   # pbd train --watch (learn/cmd_train.cpp)
  foreach(_lib pbd::runtime pbd::components_builtin pbd::idl_introspect pbd::bag pbd::vision pbd::scene_file pbd::view pbd::safety)
    if(TARGET ${_lib})
      target_link_libraries(pbd PRIVATE ${_lib})
    endif()
  endforeach()
endif()

# The simulated UR10 (pbd/robot/: `pbd ursim`): only once the simulated controller library exists.
if(TARGET pbd_ursim_core AND TARGET pbd_ursim_server)
  file(GLOB PBD_CLI_ROBOT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pbd/robot/*.cpp)
  if(NOT PBD_WITH_FRAMEWORK OR NOT TARGET pbd::runtime)
    # `pbd robot` talks DDS (robot/state, robot/control): only with the framework.
    list(FILTER PBD_CLI_ROBOT_SOURCES EXCLUDE REGEX "cmd_robot\\.cpp$")
  endif()
  target_sources(pbd PRIVATE ${PBD_CLI_ROBOT_SOURCES})
  target_link_libraries(pbd PRIVATE pbd::ursim_core pbd::ursim_server)
endif()

# Further tools (simulators, benchmarks) live in their own folders with their own CMakeLists.txt.
file(GLOB _pbd_tool_dirs RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT _pbd_tool_dirs)
foreach(_f ${_pbd_tool_dirs})
  get_filename_component(_d ${_f} DIRECTORY)
  add_subdirectory(${_d})
endforeach()
