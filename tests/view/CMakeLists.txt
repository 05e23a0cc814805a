# pbd::view (label view). view_tests: the protocol messages, the server's bookkeeping (subscriptions, demand,
# bounded queues and drops on a made-up clock), the views (plane, streamlines, TCP path, JSON), seeded fuzzing of
# client messages; no socket, no DDS. view_server_tests: the WebSocket server on DDS domains 37–41 and TCP ports
# 2001–2005, with Foxglove's own client (@foxglove/ws-protocol) and omgidl decoder from the npm fixture
# view_npm_install (tests/view/node, pinned by package-lock.json), and `pbd view` end to end. view_lab_tests: `pbd view`
# on the running simulated lab.
find_package(nlohmann_json 3 REQUIRED)
pbd_add_gtest(view_tests SOURCES test_protocol.cpp test_server_core.cpp test_views.cpp test_fuzz.cpp
              LIBS pbd::view_core pbd::lab_msgs pbd::ur_kinematics nlohmann_json::nlohmann_json LABELS view)
target_compile_definitions(view_tests PRIVATE PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

set(_pbd_view_node_dir ${CMAKE_CURRENT_BINARY_DIR}/node)
add_test(NAME view_npm_install
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/node/npm_install.sh ${CMAKE_CURRENT_SOURCE_DIR}/node ${_pbd_view_node_dir})
set_tests_properties(view_npm_install PROPERTIES FIXTURES_SETUP view_npm LABELS view TIMEOUT 320)
pbd_add_gtest(view_server_tests SOURCES test_view_server.cpp
              LIBS pbd::view pbd::components_builtin pbd::examples_data pbd::idl pbd::lab_msgs pbd::ur_kinematics nlohmann_json::nlohmann_json LABELS view
              PROPERTIES FIXTURES_REQUIRED view_npm TIMEOUT 120)
add_dependencies(view_server_tests pbd)
target_compile_definitions(view_server_tests PRIVATE PBD_CLI="$<TARGET_FILE:pbd>" PBD_VIEW_NODE_DIR="${_pbd_view_node_dir}")
# `pbd view` on the running simulated lab (domain 43, ursim ports + 2060, view port 2006): holds the lock sim_lab.
pbd_add_gtest(view_lab_tests SOURCES test_view_lab.cpp LIBS pbd::runtime nlohmann_json::nlohmann_json LABELS view
              PROPERTIES FIXTURES_REQUIRED view_npm RESOURCE_LOCK sim_lab TIMEOUT 200)
add_dependencies(view_lab_tests pbd)
target_compile_definitions(view_lab_tests PRIVATE PBD_CLI="$<TARGET_FILE:pbd>" PBD_VIEW_NODE_DIR="${_pbd_view_node_dir}"
                           PBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
