// pbd_bench_rt — the runtime side: the two components of components.hpp in a composition, hosted by
// pbd::ProcessHost (one process holding both, or one process each).
#include "bench.hpp"
#include "components.hpp"

#include <pbd/composition_loader.hpp>
#include <pbd/runtime.hpp>

#include <cstdlib>
#include <iostream>
#include <thread>

namespace pbd::bench {
std::string security_yaml();

namespace {

/// `together`: one process `both` with both components; otherwise processes `robot` and `controller`.
std::string composition_yaml(int domain, const PingOptions& o, bool together) {
  const std::string suffix = o.inline_delivery ? "_inline" : "";
  const std::string robot = "      - { type: bench_robot" + suffix + ", name: robot, params: { samples: " + std::to_string(o.samples) +
                            ", warmup: " + std::to_string(o.warmup) + ", reply_timeout_s: " +
                            std::to_string(static_cast<double>(o.reply_timeout.count()) * 1e-3) + " } }\n";
  const std::string controller = "      - { type: bench_controller" + suffix + ", name: controller }\n";
  std::string y = "name: bench_rt\n"
                  "dds: { domain: " + std::to_string(domain) + ", discovery: multicast, lease_announcement_s: 0.5 }\n"
                  "machines:\n  local: { address: 127.0.0.1 }\n" +
                  security_yaml() +
                  "processes:\n";
  if (together) {
    y += "  - name: both\n    machine: local\n    restart: never\n    components:\n" + robot + controller;
  } else {
    y += "  - name: robot\n    machine: local\n    restart: never\n    components:\n" + robot;
    y += "  - name: controller\n    machine: local\n    restart: never\n    components:\n" + controller;
  }
  return y;
}

}  // namespace

/// DDS-Security rows (security_side.cpp): $PBD_BENCH_SECURITY = sign | encrypt and $PBD_BENCH_KEYSTORE
/// (made by the parent for this domain) add `security:` to the composition; unset: none.
std::string security_yaml() {
  const char* mode = std::getenv("PBD_BENCH_SECURITY");
  const char* keys = std::getenv("PBD_BENCH_KEYSTORE");
  if (!mode || !*mode || !keys || !*keys) return "";
  return std::string("security: { keystore: \"") + keys + "\", protect: { \"robot/*\": " + mode + " }, default: " + mode + " }\n";
}

std::string bench_composition_yaml(int domain, bool together) {
  PingOptions o;
  return composition_yaml(domain, o, together);
}

namespace {

HostOptions quiet() {
  HostOptions h;
  h.min_level = Logger::Level::Warn;
  h.heartbeat_period_s = 1.0;
  return h;
}

Stats run_robot_host(const Composition& c, const std::string& process, const PingOptions& o) {
  RobotResults::global().reset();
  ProcessHost host(c, process, quiet());
  const StartReport rep = host.start();
  if (!rep.ok) return Stats{0, 0, 0, 0, 0, 0, false, "runtime: start failed: " + rep.str()};
  Stats s;
  const auto bound = o.match_timeout + std::chrono::milliseconds(10 * static_cast<long>(o.samples + o.warmup) + 5000);
  if (!RobotResults::global().wait(std::chrono::duration_cast<std::chrono::milliseconds>(bound), s)) {
    s = Stats{};
    s.error = "runtime: bench_robot did not finish in time";
  }
  host.shutdown();
  return s;
}

}  // namespace

Stats runtime_same_process(const PingOptions& o) {
  const Composition c = load_composition_text(composition_yaml(o.domain, o, true), "bench_rt_same");
  return run_robot_host(c, "both", o);
}

Stats runtime_ping(const PingOptions& o) {
  const Composition c = load_composition_text(composition_yaml(o.domain, o, false), "bench_rt_two");
  return run_robot_host(c, "robot", o);
}

void runtime_respond(int domain, const std::atomic<bool>& stop, bool inline_delivery) {
  PingOptions o;
  o.inline_delivery = inline_delivery;
  const Composition c = load_composition_text(composition_yaml(domain, o, false), "bench_rt_two");
  ProcessHost host(c, "controller", quiet());
  const StartReport rep = host.start();
  if (!rep.ok) {
    std::cerr << "runtime responder: start failed: " << rep.str() << "\n";
    return;
  }
  while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  host.shutdown();
}

}  // namespace pbd::bench
