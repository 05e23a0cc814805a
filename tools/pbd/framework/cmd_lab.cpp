// pbd run start|stop|speed F — executor/control for the DS policy executor; pbd teach start|stop|discard|save —
// recorder/control for the demo recorder. Non-interactive: one command, sent once a reader of the topic is matched
// (reliable), then the program exits (1 when no reader appeared within --wait).
#include "common.hpp"

#include <pbd/component.hpp>
#include <pbd/msg/Demonstration.h>
#include <pbd/msg/Execution.h>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <atomic>
#include <chrono>
#include <thread>

namespace {

struct LabCommandParams {
  std::string topic_kind = "executor";   // executor | recorder
  std::string action;
  std::string robot_id;
  std::string dataset;
  int64_t demo_index = -1;
  double speed_factor = 1.0;
};

std::atomic<int> g_sent{0};
std::atomic<int> g_matched{0};

/// Writes the one command as soon as a reader is matched.
class CliLabCommand : public pbd::ComponentWith<LabCommandParams> {
public:
  static void declare(pbd::Declare<CliLabCommand>& d) {
    d.type("cli_lab_command", "`pbd run` / `pbd teach`: sends one executor/control or recorder/control command")
        .choice("topic_kind", &Params::topic_kind, {"executor", "recorder"}, "which control topic")
        .param("action", &Params::action, "start, stop, speed (executor); start, stop, discard, save (recorder)")
        .param("robot_id", &Params::robot_id, "robot addressed (empty: any)")
        .param("dataset", &Params::dataset, "recorder: dataset (empty: the recorder's)")
        .param("demo_index", &Params::demo_index, "1", -1.0, 1e9, "recorder start: index (-1: next free)")
        .param("speed_factor", &Params::speed_factor, "1", 0.01, 2.0, "executor speed: the factor")
        .write("executor", &CliLabCommand::exec_out_, "executor/control", pbd::QosSpec::event(), "executor command")
        .write("recorder", &CliLabCommand::rec_out_, "recorder/control", pbd::QosSpec::event(), "recorder command");
  }
  void on_activate() override {
    timer_ = ctx().every(std::chrono::milliseconds(10), [this] {
      const Params& p = params();
      if (p.topic_kind == "executor") {
        if (exec_out_.matched() == 0) return;
        g_matched = exec_out_.matched();
        pbd::msg::ExecutorControl m;
        m.schema_version(pbd::TopicTraits<pbd::msg::ExecutorControl>::schema_version);
        m.robot_id(p.robot_id);
        m.command(p.action == "start" ? pbd::msg::EXECUTOR_START
                  : p.action == "stop" ? pbd::msg::EXECUTOR_STOP : pbd::msg::EXECUTOR_SET_SPEED_FACTOR);
        m.speed_factor(p.speed_factor);
        m.seq(1);
        m.stamp_ns(clock().now_ns());
        m.request_id("pbd-cli");
        exec_out_.write(m);
      } else {
        if (rec_out_.matched() == 0) return;
        g_matched = rec_out_.matched();
        pbd::msg::RecorderControl m;
        m.schema_version(pbd::TopicTraits<pbd::msg::RecorderControl>::schema_version);
        m.action(p.action == "start" ? pbd::msg::RECORDER_START
                 : p.action == "stop" ? pbd::msg::RECORDER_STOP
                 : p.action == "discard" ? pbd::msg::RECORDER_DISCARD : pbd::msg::RECORDER_SAVE);
        m.dataset(p.dataset);
        m.demo_index(static_cast<int32_t>(p.demo_index));
        m.robot_id(p.robot_id);
        m.stamp_ns(clock().now_ns());
        m.request_id("pbd-cli");
        rec_out_.write(m);
      }
      ctx().cancel(timer_);
      g_sent = 1;
    });
  }

private:
  pbd::Output<pbd::msg::ExecutorControl> exec_out_;
  pbd::Output<pbd::msg::RecorderControl> rec_out_;
  pbd::TimerId timer_ = 0;
};
PBD_REGISTER_COMPONENT(CliLabCommand)

int run_run(const pbd::cli::Args& args);
int run_teach(const pbd::cli::Args& args);
const pbd::cli::Command run_cmd{
    "run", "start / stop the DS policy executor, or set its speed factor (executor/control)",
    "  pbd run start|stop|speed F [--robot ID] [--wait S] [--domain N | --composition FILE [--machine M]]\n"
    "    start     explicit start: the executor checks, then runs the model to the target\n"
    "    stop      zero command; stays stopped until started\n"
    "    speed F   speed factor F (0.01..2), also while running\n"
    "    --wait S  give up when no executor is matched within S seconds (default 5)",
    &run_run};
const pbd::cli::Command teach_cmd{
    "teach", "control the demo recorder (recorder/control): start / stop / discard / save a demonstration",
    "  pbd teach start|stop|discard|save [--dataset D] [--index N] [--robot ID] [--wait S]\n"
    "            [--domain N | --composition FILE [--machine M]]\n"
    "    (hands-free takes: the recorder's `segmentation: teach_button | motion`)",
    &run_teach};

int send(const pbd::cli::Command& cmd, const pbd::cli::Args& all, const std::string& kind) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  if (args.empty()) return pbd::cli::usage_error(cmd, "an action is required");
  pbd::ComponentInstance ci;
  ci.type = "cli_lab_command";
  ci.name = "pbd_cli_" + kind;
  ci.params["topic_kind"] = kind;
  ci.params["action"] = args[0];
  double wait = 5.0;
  size_t i = 1;
  if (kind == "executor") {
    if (args[0] != "start" && args[0] != "stop" && args[0] != "speed")
      return pbd::cli::usage_error(cmd, "unknown action " + args[0] + " (start, stop, speed F)");
    if (args[0] == "speed") {
      double f = 0;
      if (args.size() < 2 || !pbd::cli::fw::to_double(args[1], f) || f < 0.01 || f > 2)
        return pbd::cli::usage_error(cmd, "speed needs a factor in 0.01..2");
      ci.params["speed_factor"] = f;
      i = 2;
    }
  } else if (args[0] != "start" && args[0] != "stop" && args[0] != "discard" && args[0] != "save") {
    return pbd::cli::usage_error(cmd, "unknown action " + args[0] + " (start, stop, discard, save)");
  }
  for (; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto v = pbd::cli::fw::value(cmd, args, i, rc);
    if (!v) return rc;
    if (a == "--robot") {
      ci.params["robot_id"] = *v;
    } else if (a == "--dataset" && kind == "recorder") {
      ci.params["dataset"] = *v;
    } else if (a == "--index" && kind == "recorder") {
      double n = 0;
      if (!pbd::cli::fw::to_double(*v, n) || n < -1) return pbd::cli::usage_error(cmd, "--index needs an integer >= -1");
      ci.params["demo_index"] = static_cast<int64_t>(n);
    } else if (a == "--wait") {
      if (!pbd::cli::fw::to_double(*v, wait) || wait <= 0) return pbd::cli::usage_error(cmd, "--wait needs seconds > 0");
    } else {
      return pbd::cli::usage_error(cmd, "unknown option " + a);
    }
  }
  pbd::Composition c;
  c.name = "pbd-cli";
  c.dds = target.composition.dds;
  c.machines = target.composition.machines;
  pbd::ProcessSpec p;
  p.name = "pbd_cli";
  p.machine = target.machine.empty() ? (c.machines.empty() ? std::string() : c.machines.front().name) : target.machine;
  if (c.machines.empty()) {
    pbd::MachineSpec m;
    m.name = "local";
    m.address = "127.0.0.1";
    c.machines.push_back(m);
    p.machine = "local";
  }
  p.components = {ci};
  c.processes = {p};
  try {
    pbd::HostOptions o;
    o.min_level = pbd::Logger::Level::Warn;
    pbd::ProcessHost host(c, p.name, o);
    const pbd::StartReport r = host.start();
    if (!r.ok) {
      std::cerr << "pbd " << cmd.name << ": " << r.str() << "\n";
      host.shutdown();
      return 1;
    }
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait);
    while (!g_sent && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (g_sent) std::this_thread::sleep_for(std::chrono::milliseconds(300));   // reliable delivery before leaving
    host.shutdown();
    if (!g_sent) {
      std::cerr << "pbd " << cmd.name << ": no " << (kind == "executor" ? "executor" : "recorder") << " on " << target.describe()
                << " within " << wait << " s\n";
      return 1;
    }
    std::cout << kind << " " << args[0] << " sent to " << g_matched.load() << " reader(s) on " << target.describe() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "pbd " << cmd.name << ": " << e.what() << "\n";
    return 1;
  }
}

int run_run(const pbd::cli::Args& args) { return send(run_cmd, args, "executor"); }
int run_teach(const pbd::cli::Args& args) { return send(teach_cmd, args, "recorder"); }

}  // namespace
