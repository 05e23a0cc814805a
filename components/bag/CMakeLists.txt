# pbd::bag — DDS recordings in MCAP (issue 11): the layout shared by the recorder, the player and `pbd bag`
# (include/pbd/bag/conventions.hpp), on pbd::mcap and pbd::raw's plain types. Needs the framework.
# The recorder: recorder_core.hpp (DDS-free core: selection, queue, writer thread, files), recorder.hpp (DDS).
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_bag SHARED src/conventions.cpp src/recorder_core.cpp src/recorder.cpp src/player.cpp src/player_dds.cpp)
  add_library(pbd::bag ALIAS pbd_bag)
  set_target_properties(pbd_bag PROPERTIES EXPORT_NAME bag OUTPUT_NAME pbd_bag)
  target_include_directories(pbd_bag PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_link_libraries(pbd_bag PUBLIC pbd::runtime pbd::mcap pbd::idl PRIVATE pbd::warnings)
  target_compile_features(pbd_bag PUBLIC cxx_std_17)
  pbd_export(pbd_bag)
  install(DIRECTORY include/pbd/bag DESTINATION include/pbd)
endif()

# The `mcap_recorder` component (DDS adapter over pbd::bag::Recorder), built into pbd::components_builtin.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_mcap_recorder_component STATIC src/mcap_recorder_component.cpp)
  target_link_libraries(pbd_mcap_recorder_component PUBLIC pbd::runtime pbd::bag PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_mcap_recorder_component>")
endif()

# The `mcap_player` component (replays a recording while active), built into pbd::components_builtin.
if(PBD_WITH_FRAMEWORK)
  add_library(pbd_mcap_player_component STATIC src/player_component.cpp)
  target_link_libraries(pbd_mcap_player_component PUBLIC pbd::runtime pbd::bag PRIVATE pbd::warnings)
  target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_mcap_player_component>")
endif()
