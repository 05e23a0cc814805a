// pbd::view — the live view server: a Foxglove WebSocket server (foxglove.websocket.v1, websocketpp on
// standalone asio) over a pbd::raw::Domain. The one implementation under `pbd view` and the `view_server`
// component.
//
//  - Every topic of the domain is advertised as it is discovered (a topic with a writer; unadvertised when
//    its last writer goes): encoding `cdr`, schema = the self-contained IDL text the recorder writes
//    (pbd::idl::idl_text, encoding `omgidl`), schema name = the DDS type name. A type this build does not
//    know has no schema and is not advertised (logged once).
//  - A raw reader of a topic exists only while some client subscribes to it (or to a view made from it):
//    nothing is read for topics nobody watches. Samples are forwarded as they arrive, timestamped with
//    their reception time.
//  - Each client has a bounded queue (ServerCore): a client that reads too slowly loses messages (counted,
//    reported to it in a status warning and in stats()), never delays the readers or the other clients.
//    Frames go to the socket only while less than `socket_budget_bytes` wait in its send buffer.
//  - The views of views.hpp are extra channels (view/...), computed from their source topics while someone
//    watches a view.
#pragma once

#include <pbd/raw.hpp>
#include <pbd/view/server_core.hpp>
#include <pbd/view/views.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace pbd::view {

/// The source topics of the views (a composition may remap them).
struct ViewTopics {
  std::string robot_state = "robot/state";
  std::string demonstrations = "demos/raw";
  std::string model = "models/ds";
  std::string target = "task/target";
  std::string safety = "safety/status";
  std::string executor = "executor/status";
};

struct ServerOptions {
  std::string address = "0.0.0.0";             ///< listen address (IPv4 or IPv6 literal)
  uint16_t port = 8765;                        ///< TCP port; 0: any free port (see ViewServer::port())
  std::vector<std::string> topics;             ///< advertise only these (empty: every topic)
  std::vector<std::string> exclude_topics;     ///< never advertise these
  CoreOptions core;                            ///< queues, limits, serverInfo
  size_t socket_budget_bytes = 1u << 20;       ///< per client: bytes in the socket's send buffer before frames wait
  size_t max_frame_bytes = 16u << 20;          ///< larger client frames: the connection is closed (1009, the
                                               ///< WebSocket limit); smaller but over core.limits: a status reply
  int reader_depth = 100;                      ///< raw reader history per topic [samples]
  bool views = true;                           ///< the view/... channels
  ViewOptions view;
  ViewTopics view_topics;
  std::function<void(const std::string&)> log; ///< one line per event (listening, clients, refusals); may be empty
};

struct ServerStats {
  CoreStats core;
  size_t readers = 0;                          ///< raw readers now (topics read)
  uint64_t samples = 0;                        ///< samples taken from the readers
  uint64_t undecodable = 0;                    ///< view source samples that did not deserialize
  std::vector<std::string> reading;            ///< topics read now
};

class ViewServer {
public:
  /// Starts listening and serving; throws pbd::ConfigError naming the address and port when it cannot listen,
  /// std::invalid_argument for bad view options.
  ViewServer(std::shared_ptr<pbd::raw::Domain> domain, ServerOptions options);
  ~ViewServer();   ///< close()
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  uint16_t port() const;                       ///< the port it listens on
  ServerStats stats() const;
  std::vector<ClientStats> client_stats() const;   ///< connected clients, in connection order
  /// Stops: closes every connection (going away), the readers, the listener. Idempotent.
  void close();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::view
