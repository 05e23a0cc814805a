# pbd::view — the live view (issue 15): a Foxglove WebSocket server (foxglove.websocket.v1) for the topics of a
# domain, and views of the lab in Foxglove's JSON schemas. Needs the framework.
#   pbd::view_core  protocol.hpp (JSON/binary messages), server_core.hpp (channels, clients, subscriptions,
#                   bounded queues, demand), views.hpp (IDL structs → foxglove.SceneUpdate / JSON views):
#                   no socket, no thread, no DDS entity; tested alone.
#   pbd::view       server.hpp: the WebSocket server (websocketpp on standalone asio, Debian
#                   libwebsocketpp-dev + libasio-dev) on pbd::raw discovery and raw readers; `pbd view` and the
#                   `view_server` component run it.
if(NOT PBD_WITH_FRAMEWORK)
  return()
endif()
find_package(nlohmann_json 3 REQUIRED)
find_path(PBD_WEBSOCKETPP_INCLUDE websocketpp/server.hpp)
find_path(PBD_ASIO_INCLUDE asio.hpp)
if(NOT PBD_WEBSOCKETPP_INCLUDE OR NOT PBD_ASIO_INCLUDE)
  message(FATAL_ERROR "pbd::view needs websocketpp and standalone asio headers (Debian: apt-get install "
                      "libwebsocketpp-dev libasio-dev; tools/setup installs them)")
endif()
find_package(Threads REQUIRED)

add_library(pbd_view_core STATIC src/protocol.cpp src/server_core.cpp src/views.cpp)
add_library(pbd::view_core ALIAS pbd_view_core)
set_target_properties(pbd_view_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(pbd_view_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pbd_view_core PUBLIC pbd::idl pbd::seds PRIVATE pbd::lab_msgs nlohmann_json::nlohmann_json pbd::warnings)
target_compile_features(pbd_view_core PUBLIC cxx_std_17)

add_library(pbd_view STATIC src/server.cpp)
add_library(pbd::view ALIAS pbd_view)
set_target_properties(pbd_view PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(pbd_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(pbd_view SYSTEM PRIVATE ${PBD_WEBSOCKETPP_INCLUDE} ${PBD_ASIO_INCLUDE})
target_compile_definitions(pbd_view PRIVATE ASIO_STANDALONE _WEBSOCKETPP_CPP11_STL_)
target_link_libraries(pbd_view PUBLIC pbd::view_core pbd::runtime PRIVATE Threads::Threads pbd::warnings)

# The `view_server` component, built into pbd::components_builtin.
add_library(pbd_view_server_component STATIC src/view_server_component.cpp)
target_link_libraries(pbd_view_server_component PUBLIC pbd::runtime pbd::view PRIVATE pbd::warnings)
target_link_libraries(pbd_components_builtin INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pbd_view_server_component>")
