// pbd run start|stop|speed F — executor/control for the DS policy executor; pbd teach start|stop|discard|save —
// recorder/control for the demo recorder. Non-interactive: one command, sent once a reader of the topic is matched
// (reliable), then the program exits (1 when no reader appeared within --wait).
// pbd teach (no action) — interactive, like the report's reception mode: keys start / stop / save / discard / quit on
// a terminal in raw mode (restored on every way out: q, Ctrl-D, Ctrl-C, SIGTERM, SIGHUP, an error), with a live line
// of the recorder (matched or not), the robot's state stream (rate, freedrive) and the dataset's demonstrations on
// demos/raw. stdin not a terminal: said so, exit 2.
#include "common.hpp"

#include <pbd/component.hpp>
#include <pbd/msg/Demonstration.h>
#include <pbd/msg/Execution.h>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <pbd/msg/Robot.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <poll.h>
#include <termios.h>
#include <thread>
#include <unistd.h>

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

struct TeachParams {
  std::string robot_id;
  std::string dataset;
};

/// `pbd teach` interactive: sends recorder/control on request; collects robot/state and the dataset's demos/raw.
class CliTeach : public pbd::ComponentWith<TeachParams> {
public:
  static void declare(pbd::Declare<CliTeach>& d) {
    d.type("cli_teach", "`pbd teach` interactive: keys to recorder/control, live recorder / robot / demos view")
        .param("robot_id", &Params::robot_id, "robot addressed (empty: any)")
        .param("dataset", &Params::dataset, "dataset (empty: the recorder's)")
        .write("recorder", &CliTeach::rec_out_, "recorder/control", pbd::QosSpec::event(), "recorder commands")
        .read("state", &CliTeach::state_in_, "robot/state", pbd::QosSpec::state_stream(), "the robot's state (rate, freedrive)")
        .read("demos", &CliTeach::demos_in_, "demos/raw", pbd::QosSpec::latched(), "the recorded demonstrations");
  }
  void on_configure() override {
    state_in_.on_sample([this](const pbd::msg::RobotState& m, const pbd::SampleInfo&) {
      if (!params().robot_id.empty() && m.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      const auto now = std::chrono::steady_clock::now();
      if (states_ == 0) rate_t0_ = now;
      ++states_;
      if (now - rate_t0_ >= std::chrono::seconds(1)) {   // rate over about a second
        rate_hz_ = static_cast<double>(states_ - rate_n0_) / std::chrono::duration<double>(now - rate_t0_).count();
        rate_t0_ = now;
        rate_n0_ = states_;
      }
      last_state_ = now;
      freedrive_ = m.freedrive();
      robot_ = m.robot_id();
    });
    demos_in_.on_sample([this](const pbd::msg::Demonstration& m, const pbd::SampleInfo&) {
      if (!params().dataset.empty() && m.dataset() != params().dataset) return;
      std::lock_guard<std::mutex> l(mu_);
      const std::string key = m.dataset() + " demo " + std::to_string(m.index());
      if (m.length() == 0) {
        if (demos_.erase({m.dataset(), m.index()})) events_.push_back(key + " withdrawn (discarded)");
      } else {
        demos_[{m.dataset(), m.index()}] = m.length();
        events_.push_back(key + ": " + std::to_string(m.length()) + " samples, " +
                          (m.time_s().empty() ? std::string("0") : std::to_string(m.time_s().back()).substr(0, 5)) +
                          " s, published on demos/raw");
      }
    });
  }
  /// false: no recorder matched (nothing sent).
  bool send(pbd::msg::RecorderAction a) {
    if (rec_out_.matched() == 0) return false;
    pbd::msg::RecorderControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::RecorderControl>::schema_version);
    m.action(a);
    m.dataset(params().dataset);
    m.demo_index(-1);
    m.robot_id(params().robot_id);
    m.stamp_ns(clock().now_ns());
    m.request_id("pbd-teach");
    return rec_out_.write(m) == pbd::WriteResult::Ok;
  }
  struct View {
    int recorders = 0;
    bool state = false;      ///< a state within the last second
    double rate_hz = 0;
    bool freedrive = false;
    std::string robot;
    size_t demos = 0;
    std::vector<std::string> events;   ///< new since the last view
  };
  View view() {
    std::lock_guard<std::mutex> l(mu_);
    View v;
    v.recorders = rec_out_.matched();
    v.state = states_ > 0 && std::chrono::steady_clock::now() - last_state_ < std::chrono::seconds(1);
    v.rate_hz = rate_hz_;
    v.freedrive = freedrive_;
    v.robot = robot_;
    v.demos = demos_.size();
    v.events.swap(events_);
    return v;
  }

private:
  pbd::Output<pbd::msg::RecorderControl> rec_out_;
  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::Demonstration> demos_in_;
  std::mutex mu_;
  uint64_t states_ = 0, rate_n0_ = 0;
  std::chrono::steady_clock::time_point rate_t0_{}, last_state_{};
  double rate_hz_ = 0;
  bool freedrive_ = false;
  std::string robot_;
  std::map<std::pair<std::string, int32_t>, uint32_t> demos_;
  std::vector<std::string> events_;
};
PBD_REGISTER_COMPONENT(CliTeach)

/// The terminal in raw mode (no line buffering, no echo; signals still raised: Ctrl-C is SIGINT) while it lives.
class RawTerminal {
public:
  explicit RawTerminal(int fd) : fd_(fd) {
    if (tcgetattr(fd_, &old_) != 0) return;
    termios raw = old_;
    raw.c_lflag &= static_cast<tcflag_t>(~(ICANON | ECHO));
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    ok_ = tcsetattr(fd_, TCSANOW, &raw) == 0;
  }
  ~RawTerminal() {
    if (ok_) tcsetattr(fd_, TCSANOW, &old_);
  }
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;
  bool ok() const { return ok_; }

private:
  int fd_;
  termios old_{};
  bool ok_ = false;
};

const char* const kTeachKeys =
    "keys: r / space start or stop a demonstration, s save, d discard (the current or last one), h help, q quit";

int teach_interactive(const pbd::cli::Command& cmd, const pbd::inspect::Target& target, const pbd::cli::Args& args) {
  int rc = 0;
  pbd::ComponentInstance ci;
  ci.type = "cli_teach";
  ci.name = "pbd_cli_teach";
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto v = pbd::cli::fw::value(cmd, args, i, rc);
    if (!v) return rc;
    if (a == "--robot") ci.params["robot_id"] = *v;
    else if (a == "--dataset") ci.params["dataset"] = *v;
    else return pbd::cli::usage_error(cmd, "unknown option " + a + " (interactive: --dataset, --robot)");
  }
  if (::isatty(STDIN_FILENO) != 1) {
    std::cerr << "pbd teach: stdin is not a terminal: the interactive mode reads keys from one; without a terminal "
                 "use pbd teach start|stop|discard|save\n";
    return 2;
  }
  const pbd::Composition c = pbd::cli::fw::cli_composition(target, ci);
  pbd::cli::fw::InterruptFlag interrupt;   // before the raw mode: a signal ends the loop, the guard restores
  try {
    pbd::HostOptions o;
    o.min_level = pbd::Logger::Level::Error;
    pbd::ProcessHost host(c, c.processes.front().name, o);
    const pbd::StartReport r = host.start();
    if (!r.ok) {
      std::cerr << "pbd teach: " << r.str() << "\n";
      host.shutdown();
      return 1;
    }
    auto* t = dynamic_cast<CliTeach*>(host.component(ci.name));
    RawTerminal raw(STDIN_FILENO);
    if (!raw.ok()) {
      host.shutdown();
      std::cerr << "pbd teach: cannot put the terminal in raw mode\n";
      return 1;
    }
    const bool tty_out = ::isatty(STDOUT_FILENO) == 1;
    std::cout << "pbd teach on " << target.describe() << " — " << kTeachKeys << "\n" << std::flush;
    bool recording = false;
    auto recording_since = std::chrono::steady_clock::now();
    std::string last_status;
    int quit = 0;   // 1: a key, 2: a signal
    while (!quit) {
      if (interrupt.interrupted()) {
        quit = 2;
        break;
      }
      pollfd pfd{STDIN_FILENO, POLLIN, 0};
      char key = 0;
      if (::poll(&pfd, 1, 100) > 0 && (pfd.revents & (POLLIN | POLLHUP))) {
        const ssize_t n = ::read(STDIN_FILENO, &key, 1);
        if (n == 0 && (pfd.revents & POLLHUP)) quit = 1;   // the terminal went away
      }
      std::string said;
      auto act = [&](pbd::msg::RecorderAction a, const char* name) {
        const bool sent = t->send(a);
        said = std::string("> ") + name + (sent ? " sent" : ": no recorder matched (nothing sent)");
        return sent;
      };
      switch (key) {
        case 'r': case 'R': case ' ':
          if (!recording) {
            if (act(pbd::msg::RECORDER_START, "start")) {
              recording = true;
              recording_since = std::chrono::steady_clock::now();
            }
          } else if (act(pbd::msg::RECORDER_STOP, "stop")) {
            recording = false;
          }
          break;
        case 's': case 'S': act(pbd::msg::RECORDER_SAVE, "save"); break;
        case 'd': case 'D':
          if (act(pbd::msg::RECORDER_DISCARD, "discard")) recording = false;
          break;
        case 'h': case 'H': case '?': said = kTeachKeys; break;
        case 'q': case 'Q': case 4 /* Ctrl-D */: quit = 1; break;
        default: break;
      }
      CliTeach::View v = t->view();
      char status[300];
      std::snprintf(status, sizeof status, "recorder %s | robot %s | %zu demo%s on demos/raw | %s",
                    v.recorders > 0 ? "matched" : "NOT matched",
                    v.state ? ((v.robot.empty() ? std::string("?") : v.robot) + " " +
                               (v.rate_hz > 0 ? std::to_string(static_cast<int>(v.rate_hz + 0.5)) : std::string("?")) +
                               " Hz, freedrive " + (v.freedrive ? "on" : "off")).c_str()
                            : "no state",
                    v.demos, v.demos == 1 ? "" : "s",
                    recording ? ("RECORDING " + std::to_string(std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                                                            recording_since).count()).substr(0, 4) + " s").c_str()
                              : "idle");
      if (!said.empty()) v.events.insert(v.events.begin(), said);
      if (tty_out) {   // events above, the status line rewritten in place when it changed
        for (const auto& e : v.events) std::cout << "\r\033[K" << e << "\n";
        if (!v.events.empty() || status != last_status) std::cout << "\r\033[K" << status << std::flush;
      } else {
        for (const auto& e : v.events) std::cout << e << "\n";
        if (status != last_status) std::cout << status << "\n";
        std::cout << std::flush;
      }
      last_status = status;
    }
    std::cout << (tty_out ? "\r\033[K" : "") << (quit == 2 ? "interrupted" : "quit")
              << (recording ? " (a demonstration was being recorded: the recorder keeps it until stop / discard)" : "") << "\n"
              << std::flush;
    host.shutdown();
    return quit == 2 ? 130 : 0;
  } catch (const std::exception& e) {
    std::cerr << "\npbd teach: " << e.what() << "\n";
    return 1;
  }
}

int run_run(const pbd::cli::Args& args);
int run_teach(const pbd::cli::Args& args);
const pbd::cli::Command run_cmd{
    "run", "start / stop the DS policy executor, or set its speed factor (executor/control)",
    "  pbd run start|stop|speed F [--robot ID] [--wait S] [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
    "    start     explicit start: the executor checks, then runs the model to the target\n"
    "    stop      zero command; stays stopped until started\n"
    "    speed F   speed factor F (0.01..2), also while running\n"
    "    --wait S  give up when no executor is matched within S seconds (default 5)",
    &run_run};
const pbd::cli::Command teach_cmd{
    "teach", "control the demo recorder (recorder/control): start / stop / discard / save a demonstration",
    "  pbd teach start|stop|discard|save [--dataset D] [--index N] [--robot ID] [--wait S]\n"
    "            [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
    "  pbd teach [--dataset D] [--robot ID] [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
    "    interactive (stdin a terminal): r / space start or stop, s save, d discard, h help, q quit; a live line of\n"
    "    the recorder, the robot's state stream and the demonstrations on demos/raw\n"
    "    (hands-free takes: the recorder's `segmentation: teach_button | motion`)",
    &run_teach};

int send(const pbd::cli::Command& cmd, const pbd::cli::Args& all, const std::string& kind) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  if (kind == "recorder" && (args.empty() || args[0].rfind("--", 0) == 0)) return teach_interactive(cmd, target, args);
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
  const pbd::Composition c = pbd::cli::fw::cli_composition(target, ci);
  try {
    pbd::HostOptions o;
    o.min_level = pbd::Logger::Level::Warn;
    pbd::ProcessHost host(c, c.processes.front().name, o);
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
