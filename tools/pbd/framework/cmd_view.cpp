// pbd view [--port 8765] [TOPIC...] — a live view of a DDS domain for Foxglove Studio: a WebSocket server
// (foxglove.websocket.v1, pbd::view::ViewServer) that advertises every topic as it is discovered with the
// omgidl schema the recorder writes, reads a topic only while a client watches it, drops (counting) for a
// slow client, and adds the lab's views (view/tcp_path, view/demonstrations, view/model, view/target,
// view/safety, view/executor). Ctrl-C (SIGINT/SIGTERM) stops and prints the counts.
#include "common.hpp"

#include <pbd/view/server.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <thread>

namespace {

std::atomic<bool> g_stop{false};
void on_stop(int) { g_stop = true; }

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{
    "view", "serve a DDS domain live to Foxglove Studio (Foxglove WebSocket protocol; connect to ws://HOST:PORT)",
    "  pbd view [TOPIC...] [options] [--domain N | --composition FILE [--machine M]]\n"
    "    TOPIC...                advertise only these topics (default: every topic discovered)\n"
    "    --port P                TCP port (default 8765; 0: any free port, printed)\n"
    "    --address A             listen address (default 0.0.0.0: every interface; 127.0.0.1: this host only)\n"
    "    --exclude-topic NAME    never advertise NAME (repeatable)\n"
    "    --no-views              no view/... channels (TCP path, demonstrations, streamlines, target, safety, executor)\n"
    "    --queue N               per client: queued messages before drops (default 256); --queue-mb MB (default 8)\n"
    "    --depth N               reader history depth per topic (default 100)\n"
    "    --duration S            stop after S seconds (default: until Ctrl-C)\n"
    "    --quiet                 no event lines and no summary\n"
    "  Foxglove Studio: Open connection > Foxglove WebSocket > ws://HOST:PORT; layout: config/foxglove/lab_layout.json",
    &run};

int run(const pbd::cli::Args& all) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  pbd::view::ServerOptions o;
  double duration = 0;
  bool quiet = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto val = [&]() -> std::optional<std::string> { return pbd::cli::fw::value(cmd, args, i, rc); };
    double d = 0;
    if (a == "--port") {
      auto v = val();
      if (!v) return rc;
      if (!pbd::cli::fw::to_double(*v, d) || d < 0 || d > 65535 || d != static_cast<double>(static_cast<int>(d)))
        return pbd::cli::usage_error(cmd, "--port needs an integer 0..65535, got " + *v);
      o.port = static_cast<uint16_t>(d);
    } else if (a == "--address") {
      auto v = val();
      if (!v) return rc;
      o.address = *v;
    } else if (a == "--exclude-topic") {
      auto v = val();
      if (!v) return rc;
      o.exclude_topics.push_back(*v);
    } else if (a == "--no-views") {
      o.views = false;
    } else if (a == "--queue" || a == "--queue-mb" || a == "--depth") {
      auto v = val();
      if (!v) return rc;
      if (!pbd::cli::fw::to_double(*v, d) || !(d > 0)) return pbd::cli::usage_error(cmd, a + " needs a number > 0, got " + *v);
      if (a == "--queue") o.core.queue_messages = static_cast<size_t>(std::max(1.0, d));
      if (a == "--queue-mb") o.core.queue_bytes = static_cast<size_t>(d * 1e6);
      if (a == "--depth") o.reader_depth = static_cast<int>(std::min(std::max(1.0, d), 100000.0));
    } else if (a == "--duration") {
      auto v = val();
      if (!v || !pbd::cli::fw::seconds(cmd, a, *v, duration, rc)) return rc;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      return pbd::cli::usage_error(cmd, "unknown option " + a);
    } else {
      o.topics.push_back(a);
    }
  }
  if (!quiet) o.log = [](const std::string& line) { std::cerr << "pbd " << line << "\n"; };
  o.core.name = "pbd view";
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  try {
    auto domain = std::make_shared<pbd::raw::Domain>(target.composition, target.machine, "pbd-view");
    o.core.metadata = {{"target", target.describe()}};
    auto server = std::make_unique<pbd::view::ViewServer>(domain, o);
    std::cerr << "pbd view: serving " << target.describe() << " on ws://" << o.address << ":" << server->port()
              << " (Foxglove WebSocket); Ctrl-C stops" << std::endl;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration);
    while (!g_stop && (duration <= 0 || std::chrono::steady_clock::now() < end))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const pbd::view::ServerStats s = server->stats();
    server->close();
    server.reset();
    if (!quiet) {
      std::cout << "pbd view: " << s.core.connections << " clients served, " << s.core.channels << " channels, "
                << s.core.sent << " messages sent, " << s.core.dropped << " dropped for slow clients, "
                << s.core.refused << " client messages refused\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "pbd view: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace
