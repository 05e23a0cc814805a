// The `view_server` component: a thin adapter over pbd::view::ViewServer for compositions. Serves the domain's
// topics and the lab's views to Foxglove Studio over WebSocket (foxglove.websocket.v1) from configure to
// cleanup, on a DDS participant of its own (pbd::raw::own_domain: it sees its own process's topics too).
// Its topics are the domain's, discovered at run time (raw, like mcap_recorder): it declares no port.
#include <pbd/component.hpp>
#include <pbd/raw.hpp>
#include <pbd/view/server.hpp>

#include <chrono>
#include <memory>

namespace pbd::view {

struct ViewServerParams {
  std::string address = "0.0.0.0";       // listen address (IP literal)
  int64_t port = 8765;                   // TCP port, 1..65535
  std::vector<std::string> topics;       // advertise only these (empty: every topic)
  std::vector<std::string> exclude;      // never advertise these
  int64_t queue = 256;                   // per client: queued messages before drops, 1..1e6
  double queue_mb = 8;                   // per client: queued bytes before drops [10^6 bytes], 0.001..1e4
  int64_t depth = 100;                   // raw reader history per topic [samples], 1..100000
  bool views = true;                     // the view/... channels
  std::string robot_state = "robot/state";       // view sources (as remapped in the composition)
  std::string demonstrations = "demos/raw";
  std::string model = "models/ds";
  std::string target = "task/target";
  std::string safety = "safety/status";
  std::string executor = "executor/status";
  int64_t tcp_path_points = 1500;        // points kept of the TCP's path, 2..100000
  double tcp_period_s = 0.125;           // view/tcp_path at most this often [s], 0..10
  int64_t streamline_seeds = 6;          // streamline seeds per side of the grid on the demonstration plane, 1..50
  double stats_period_s = 10;            // log the server's counts this often while a client is connected [s], 0: never
};

class ViewServerComponent : public pbd::ComponentWith<ViewServerParams> {
public:
  static void declare(pbd::Declare<ViewServerComponent>& d) {
    d.type("view_server", "Live view for Foxglove Studio: a WebSocket server (foxglove.websocket.v1) advertising every "
                          "topic of the domain with its omgidl schema, read only while watched, plus views of the "
                          "lab (TCP path, demonstrations, streamlines, target, safety, executor) in Foxglove schemas")
        .param("address", &Params::address, "listen address (IP literal; 0.0.0.0: every interface)")
        .param("port", &Params::port, "1", 1.0, 65535.0, "TCP port (Foxglove Studio: ws://HOST:PORT)")
        .param("topics", &Params::topics, "advertise only these topics (empty: every topic)")
        .param("exclude", &Params::exclude, "never advertise these topics")
        .param("queue", &Params::queue, "1", 1.0, 1e6, "per client: queued messages before drops (counted)")
        .param("queue_mb", &Params::queue_mb, "MB", 0.001, 1e4, "per client: queued bytes before drops [10^6 bytes]")
        .param("depth", &Params::depth, "1", 1.0, 100000.0, "raw reader history depth per topic [samples]")
        .param("views", &Params::views, "publish the view/... channels")
        .param("robot_state", &Params::robot_state, "topic of the RobotState the TCP path view follows")
        .param("demonstrations", &Params::demonstrations, "topic of the Demonstrations drawn as lines")
        .param("model", &Params::model, "topic of the DsModel whose streamlines are drawn")
        .param("target", &Params::target, "topic of the Target drawn and applied to the streamlines")
        .param("safety", &Params::safety, "topic of the SafetyStatus the safety view shows")
        .param("executor", &Params::executor, "topic of the ExecutorStatus the executor view shows")
        .param("tcp_path_points", &Params::tcp_path_points, "1", 2.0, 100000.0, "points kept of the TCP's path")
        .param("tcp_period_s", &Params::tcp_period_s, "s", 0.0, 10.0, "view/tcp_path at most this often")
        .param("streamline_seeds", &Params::streamline_seeds, "1", 1.0, 50.0,
               "streamline seeds per side of the grid on the demonstration plane")
        .param("stats_period_s", &Params::stats_period_s, "s", 0.0, 3600.0,
               "log the counts (clients, sent, dropped) this often while a client is connected (0: never)");
  }

  void on_configure() override {
    const Params& p = params();
    ServerOptions o;
    o.address = p.address;
    o.port = static_cast<uint16_t>(p.port);
    o.topics = p.topics;
    o.exclude_topics = p.exclude;
    o.core.name = "pbd view_server " + ctx().name();
    o.core.metadata = {{"process", ctx().process()}, {"component", ctx().name()}};
    o.core.queue_messages = static_cast<size_t>(p.queue);
    o.core.queue_bytes = static_cast<size_t>(p.queue_mb * 1e6);
    o.reader_depth = static_cast<int>(p.depth);
    o.views = p.views;
    o.view_topics = {p.robot_state, p.demonstrations, p.model, p.target, p.safety, p.executor};
    o.view.tcp_path_points = static_cast<size_t>(p.tcp_path_points);
    o.view.tcp_period_s = p.tcp_period_s;
    o.view.streamline_seeds = static_cast<int>(p.streamline_seeds);
    // the server's threads (sockets, discovery, readers) log through the component's executor
    o.log = [this](const std::string& line) { ctx().post([this, line] { log().info(line); }); };
    domain_ = pbd::raw::own_domain(ctx(), "view_server/" + ctx().process() + "/" + ctx().name());
    try {
      server_ = std::make_unique<ViewServer>(domain_, o);   // throws naming the address and port
    } catch (const std::invalid_argument& e) {
      throw pbd::ConfigError(std::string("view_server: ") + e.what());
    }
    if (p.stats_period_s > 0) {
      timer_ = ctx().every(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(p.stats_period_s)),
                           [this] { report(false); });
    }
  }

  void on_cleanup() override { release(); }
  void on_shutdown() override { release(); }

private:
  void report(bool always) {
    if (!server_) return;
    const ServerStats s = server_->stats();
    if (!always && s.core.clients == 0) return;
    log().info("view server: " + std::to_string(s.core.clients) + " clients, " + std::to_string(s.core.channels) +
               " channels, " + std::to_string(s.readers) + " topics read, " + std::to_string(s.core.sent) + " sent, " +
               std::to_string(s.core.dropped) + " dropped for slow clients, " + std::to_string(s.core.refused) +
               " client messages refused");
  }
  void release() {
    if (timer_) ctx().cancel(timer_);
    timer_ = 0;
    if (!server_) return;
    report(true);
    server_->close();
    server_.reset();
    domain_.reset();
  }

  std::shared_ptr<pbd::raw::Domain> domain_;
  std::unique_ptr<ViewServer> server_;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::view

PBD_REGISTER_COMPONENT(pbd::view::ViewServerComponent)
