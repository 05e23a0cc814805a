// pbd_bench_ur10 — the UR10 control hop end to end, against the simulated controller over TCP:
//
//   simulator step k emits its state (RTDE) → ur10_bridge → robot/state → a subscriber component computes a
//   TwistCommand from that state → robot/cmd_twist → ur10_bridge → speedl line (script_lines) or RTDE input
//   registers (rtde_registers) → the simulator
//
// Latency = wall time from the end of the simulator's step k (its state package flushed) until the first
// streaming command arrives at the simulator (Server::wait_for_command). A cycle counts only when the command
// applied in step k+1 is the one computed from state k (the command's vx is a function of the state's
// controller timestamp, so the simulator recognises it exactly); otherwise the reply missed its cycle.
// Jitter = |interval between consecutive robot/state stamps (when the bridge received each package) − period|,
// and the same for the simulator's own step emission times (the baseline: the machine's scheduling).
//
//   pbd_bench_ur10 [--duration S] [--model ur10|ur10e|both] [--path script_lines|rtde_registers|both] [--domain N]
#include <pbd/component.hpp>
#include <pbd/runtime.hpp>
#include <pbd/ur10/socket.hpp>
#include <pbd/ur10/ur10_bridge.hpp>
#include <pbd/ursim/server.hpp>
#include <pbd/ursim/sim_controller.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace std::chrono_literals;

/// The command's vx as a function of the state's controller time: small (±0.02 m/s, ±13 mm), smooth, and
/// bit-identical at both ends.
double command_vx(double controller_time_s) { return 0.02 * std::sin(2.0 * M_PI * 0.25 * controller_time_s); }

/// Subscriber: on every robot/state (inline), once commanding, answers with a TwistCommand; records the
/// state stamps for the jitter.
class BenchUr10Probe : public pbd::Component {
public:
  static void declare(pbd::Declare<BenchUr10Probe>& d) {
    d.type("bench_ur10_probe", "pbd_bench_ur10: answers every robot/state with a twist command")
        .read("state", &BenchUr10Probe::state_in_, "robot/state", pbd::QosSpec::state_stream(), "robot state")
        .when_inactive()
        .inline_delivery()
        .write("twist", &BenchUr10Probe::twist_out_, "robot/cmd_twist", pbd::QosSpec::command(), "twist commands")
        .write("control", &BenchUr10Probe::control_out_, "robot/control", pbd::QosSpec::event(), "START");
  }
  void on_configure() override {
    stamps_.reserve(1 << 20);
    cmd_.robot_id("ur10");
    cmd_.schema_version(pbd::msg::TwistCommand_SCHEMA_VERSION);
    cmd_.acceleration(1.0);
    cmd_.horizon_s(0.1);
    cmd_.source("bench_ur10_probe");
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      if (commanding_.load(std::memory_order_relaxed)) {
        cmd_.seq(cmd_.seq() + 1);
        cmd_.stamp_ns(clock().now_ns());
        cmd_.state_stamp_ns(s.stamp_ns());
        cmd_.twist().linear().x(command_vx(s.controller_time_s()));
        twist_out_.write(cmd_);
      }
      if (recording_.load(std::memory_order_relaxed)) {
        std::lock_guard<std::mutex> l(mu_);
        stamps_.push_back({s.seq(), s.stamp_ns()});
      }
      received_.fetch_add(1, std::memory_order_relaxed);
    });
  }
  bool matched() const { return twist_out_.matched() > 0 && control_out_.matched() > 0; }
  uint64_t received() const { return received_.load(); }
  void start_robot() {
    pbd::msg::RobotControl m;
    m.schema_version(pbd::msg::RobotControl_SCHEMA_VERSION);
    m.robot_id("ur10");
    m.seq(1);
    m.stamp_ns(clock().now_ns());
    m.command(pbd::msg::ROBOT_START);
    control_out_.write(m);
  }
  void commanding(bool on) { commanding_.store(on); }
  void recording(bool on) { recording_.store(on); }
  std::vector<std::pair<uint64_t, int64_t>> stamps() {
    std::lock_guard<std::mutex> l(mu_);
    return stamps_;
  }

private:
  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Output<pbd::msg::TwistCommand> twist_out_;
  pbd::Output<pbd::msg::RobotControl> control_out_;
  pbd::msg::TwistCommand cmd_;
  std::atomic<bool> commanding_{false}, recording_{false};
  std::atomic<uint64_t> received_{0};
  std::mutex mu_;
  std::vector<std::pair<uint64_t, int64_t>> stamps_;
};

/// The simulator on its own thread, stepped on absolute deadlines; measures each cycle.
class SimBench {
public:
  SimBench(pbd::ursim::Model model) : ctl_(model) {
    pbd::ursim::ServerConfig cfg;
    cfg.port_base = -1;
    server_ = std::make_unique<pbd::ursim::Server>(ctl_, cfg);
  }
  const pbd::ursim::Ports& ports() const { return server_->ports(); }
  double period() const { return ctl_.period(); }
  void start() { th_ = std::thread([this] { run(); }); }
  void measure(bool on) { measuring_.store(on); }
  void stop() {
    stop_.store(true);
    server_->request_stop();
    if (th_.joinable()) th_.join();
  }
  uint64_t started_clients() const { return server_->rtde_running_clients(); }
  // results (read after stop())
  std::vector<double> latency_s;   // cycles whose reply applied in the next step
  uint64_t cycles = 0, missed = 0, excluded = 0;
  std::vector<double> emit_times;  // wall time of each measured step's end

private:
  void run() {
    const double P = ctl_.period();
    latency_s.reserve(1 << 20);
    emit_times.reserve(1 << 20);
    double next = pbd::ur10::net::monotonic_now();
    double prev_time = -1;
    double pending_latency = -1;   // the previous cycle's first arrival (or -1: none)
    bool prev_measured = false, prev_missed = false;
    while (!stop_.load()) {
      server_->step_once();
      const double t_emit = pbd::ur10::net::monotonic_now();
      const double t_state = ctl_.state().timestamp;
      // The command applied in this step: the reply to the previous state?
      if (prev_measured) {
        const pbd::ursim::GroundTruth g = ctl_.ground_truth();
        const bool ok = g.command == "speedl" && g.commanded[0] == command_vx(prev_time) && pending_latency >= 0;
        ++cycles;
        if (!ok) {
          ++missed;
          prev_missed = true;
        } else if (prev_missed) {   // the first arrival may have been the late reply to the cycle before
          ++excluded;
          prev_missed = false;
        } else {
          latency_s.push_back(pending_latency);
        }
      }
      const bool measuring = measuring_.load();
      if (measuring) emit_times.push_back(t_emit);
      prev_measured = measuring;
      prev_time = t_state;
      pending_latency = -1;
      next += P;
      double now = pbd::ur10::net::monotonic_now();
      if (now > next + 0.25) next = now;   // far behind: restart the schedule
      while (now < next && !stop_.load()) {
        if (pending_latency < 0) {
          if (server_->wait_for_command(next - now)) pending_latency = pbd::ur10::net::monotonic_now() - t_emit;
        } else {
          server_->poll_io(next - now);
        }
        now = pbd::ur10::net::monotonic_now();
      }
    }
  }

  pbd::ursim::SimController ctl_;
  std::unique_ptr<pbd::ursim::Server> server_;
  std::atomic<bool> stop_{false}, measuring_{false};
  std::thread th_;
};

pbd::Composition composition(int domain, const pbd::ursim::Ports& ports, const std::string& model,
                             const std::string& path, double frequency) {
  pbd::Composition c;
  c.name = "pbd-bench-ur10";
  c.dds.domain = domain;
  pbd::MachineSpec m;
  m.name = "local";
  m.address = "127.0.0.1";
  c.machines.push_back(m);
  pbd::ProcessSpec p;
  p.name = "bench";
  p.machine = "local";
  pbd::ComponentInstance bridge;
  bridge.type = "ur10_bridge";
  bridge.name = "bridge";
  bridge.params = {{"rtde_port", int64_t{ports.rtde}},
                   {"script_port", int64_t{ports.realtime}},
                   {"dashboard_port", int64_t{ports.dashboard}},
                   {"model", model},
                   {"frequency", frequency},
                   {"command_path", path}};
  pbd::ComponentInstance probe;
  probe.type = "bench_ur10_probe";
  probe.name = "probe";
  p.components = {bridge, probe};
  c.processes.push_back(p);
  return c;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}
double worst(const std::vector<double>& v) { return v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end()); }

bool wait_for(const std::function<bool()>& pred, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

struct Row {
  std::string model, path;
  double rate = 0;
  uint64_t cycles = 0, missed = 0, excluded = 0, states = 0, gaps = 0;
  double lat_p50 = 0, lat_p99 = 0, lat_max = 0;
  double jit_p50 = 0, jit_p99 = 0, jit_max = 0;
  double sim_jit_p99 = 0, sim_jit_max = 0;
};

bool run_one(const std::string& model_name, const std::string& path, double duration, int domain, Row& row) {
  const pbd::ursim::Model model = model_name == "ur10e" ? pbd::ursim::Model::UR10e : pbd::ursim::Model::UR10;
  SimBench sim(model);
  const double P = sim.period();
  sim.start();
  pbd::HostOptions o;
  o.min_level = std::getenv("PBD_BENCH_VERBOSE") ? pbd::Logger::Level::Info : pbd::Logger::Level::Warn;
  pbd::ProcessHost host(composition(domain, sim.ports(), model_name, path, 1.0 / P), "bench", o);
  const pbd::StartReport r = host.start();
  if (!r.ok) {
    std::cerr << "pbd_bench_ur10: the host did not start: " << r.str() << "\n";
    sim.stop();
    return false;
  }
  auto* probe = dynamic_cast<BenchUr10Probe*>(host.component("probe"));
  auto* bridge = dynamic_cast<pbd::ur10::Ur10Bridge*>(host.component("bridge"));
  bool ok = probe && bridge && wait_for([&] { return probe->matched() && probe->received() > 10; }, 10.0);
  if (ok) {
    probe->start_robot();
    ok = wait_for([&] { return bridge->stats().started; }, 5.0);
  }
  if (!ok) {
    std::cerr << "pbd_bench_ur10: the bridge did not start\n";
    host.shutdown();
    sim.stop();
    return false;
  }
  probe->commanding(true);
  std::this_thread::sleep_for(1s);   // warm-up (not measured)
  probe->recording(true);
  sim.measure(true);
  std::this_thread::sleep_for(std::chrono::duration<double>(duration));
  sim.measure(false);
  probe->recording(false);
  std::this_thread::sleep_for(50ms);
  probe->commanding(false);
  const auto stamps = probe->stamps();
  const auto stats = bridge->stats();
  host.shutdown();
  sim.stop();

  row.model = model_name;
  row.path = path;
  row.rate = 1.0 / P;
  row.cycles = sim.cycles;
  row.missed = sim.missed;
  row.excluded = sim.excluded;
  std::vector<double> lat_us;
  lat_us.reserve(sim.latency_s.size());
  for (double s : sim.latency_s) lat_us.push_back(s * 1e6);
  row.lat_p50 = percentile(lat_us, 0.5);
  row.lat_p99 = percentile(lat_us, 0.99);
  row.lat_max = worst(lat_us);
  std::vector<double> jit;
  for (size_t i = 1; i < stamps.size(); ++i) {
    if (stamps[i].first != stamps[i - 1].first + 1) {
      ++row.gaps;   // a state lost between the bridge and the subscriber (best effort)
      continue;
    }
    jit.push_back(std::abs(static_cast<double>(stamps[i].second - stamps[i - 1].second) * 1e-3 - P * 1e6));
  }
  row.states = stamps.size();
  row.jit_p50 = percentile(jit, 0.5);
  row.jit_p99 = percentile(jit, 0.99);
  row.jit_max = worst(jit);
  std::vector<double> sj;
  for (size_t i = 1; i < sim.emit_times.size(); ++i) sj.push_back(std::abs((sim.emit_times[i] - sim.emit_times[i - 1]) - P) * 1e6);
  row.sim_jit_p99 = percentile(sj, 0.99);
  row.sim_jit_max = worst(sj);
  if (stats.commands_refused > 0) {
    std::cerr << "pbd_bench_ur10: note: the bridge refused " << stats.commands_refused << " commands ("
              << stats.refused_stale << " stale)\n";
  }
  return true;
}

int usage(const char* why) {
  std::cerr << "pbd_bench_ur10: " << why
            << "\nusage: pbd_bench_ur10 [--duration S (60)] [--model ur10|ur10e|both] "
               "[--path script_lines|rtde_registers|both] [--domain N (229)]\n";
  return 2;
}

}  // namespace

PBD_REGISTER_COMPONENT(BenchUr10Probe)

int main(int argc, char** argv) {
  double duration = 60;
  std::string model = "both", path = "both";
  int domain = 229;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage("help");
      return 0;
    }
    if (i + 1 >= argc) return usage((a + " needs a value").c_str());
    const std::string v = argv[++i];
    if (a == "--duration") {
      duration = std::atof(v.c_str());
      if (!(duration > 0)) return usage("--duration needs seconds > 0");
    } else if (a == "--model") {
      if (v != "ur10" && v != "ur10e" && v != "both") return usage("--model: ur10, ur10e or both");
      model = v;
    } else if (a == "--path") {
      if (v != "script_lines" && v != "rtde_registers" && v != "both") return usage("--path: script_lines, rtde_registers or both");
      path = v;
    } else if (a == "--domain") {
      domain = std::atoi(v.c_str());
      if (domain < 0 || domain > 232) return usage("--domain: 0..232");
    } else {
      return usage(("unknown option " + a).c_str());
    }
  }
  std::vector<std::string> models = model == "both" ? std::vector<std::string>{"ur10", "ur10e"} : std::vector<std::string>{model};
  std::vector<std::string> paths =
      path == "both" ? std::vector<std::string>{"script_lines", "rtde_registers"} : std::vector<std::string>{path};
  std::vector<Row> rows;
  for (const auto& m : models) {
    for (const auto& p : paths) {
      std::cerr << "pbd_bench_ur10: " << m << " " << p << " for " << duration << " s ...\n";
      Row r;
      if (!run_one(m, p, duration, domain, r)) return 1;
      rows.push_back(r);
    }
  }
  std::printf("latency: simulator state emitted -> bridge -> robot/state -> subscriber -> robot/cmd_twist -> bridge -> "
              "command at the simulator [us]; jitter: |robot/state stamp interval - period| [us]; %.0f s each\n\n", duration);
  std::printf("| model | rate | command path | cycles | missed | latency p50 | latency p99 | latency worst | state jitter p50 | "
              "state jitter p99 | state jitter worst | simulator jitter p99 | simulator jitter worst |\n");
  std::printf("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    std::printf("| %s | %.0f Hz | %s | %llu | %llu (%.2f %%) | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f |\n", r.model.c_str(),
                r.rate, r.path.c_str(), static_cast<unsigned long long>(r.cycles), static_cast<unsigned long long>(r.missed),
                r.cycles ? 100.0 * static_cast<double>(r.missed) / static_cast<double>(r.cycles) : 0.0, r.lat_p50, r.lat_p99,
                r.lat_max, r.jit_p50, r.jit_p99, r.jit_max, r.sim_jit_p99, r.sim_jit_max);
  }
  std::printf("\nmissed: the command applied in the next simulator step was not the reply to the state (reply later than "
              "one period); such cycles are not in the latency percentiles.\n");
  for (const Row& r : rows) {
    if (r.gaps || r.excluded) {
      std::printf("%s %s: %llu state samples lost to the subscriber (best effort), %llu cycles right after a miss not "
                  "counted\n", r.model.c_str(), r.path.c_str(), static_cast<unsigned long long>(r.gaps),
                  static_cast<unsigned long long>(r.excluded));
    }
  }
  return 0;
}
