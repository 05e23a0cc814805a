// The live `pbd` commands end to end: the real `pbd` binary (a child process) against components hosted in this test
// over DDS.
//  * pbd train --watch: a preprocessor + trainer learn from a probe's demonstrations; the watch shows the request, the
//    progress reports (phase, K, iteration, cost, violation, elapsed) and the published model, and exits 0; run again
//    it finds the request already done; no trainer on the domain: a clear message, exit 1; Ctrl-C: exit 130.
//  * pbd teach (interactive) through a pseudo-terminal: keys start / stop / discard / quit drive a demo_recorder fed
//    by a robot/state probe; the live line shows the recorder, the state stream and the demo count; the terminal is
//    in raw mode while it runs and restored after q and after SIGTERM; stdin not a terminal is said so (exit 2).
// DDS domains 46 (trainer), 47 (nobody), 48 (recorder). Wall-clock waits are hang guards only.
#include "../common/host_test_util.hpp"

#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/Robot.h>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <memory>
#include <mutex>
#include <poll.h>
#include <pty.h>
#include <random>
#include <string>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <thread>
#include <unistd.h>
#include <vector>

using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

/// A child process running `pbd`, its output (stdout + stderr, or the terminal's) collected by a thread.
class Child {
public:
  enum class Io { Pipe, Pty };
  Child(const std::vector<std::string>& args, Io io) {
    int out_fd = -1;
    if (io == Io::Pty) {
      if (::openpty(&fd_, &slave_, nullptr, nullptr, nullptr) != 0) throw std::runtime_error("openpty failed");
    } else {
      int p[2];
      if (::pipe(p) != 0) throw std::runtime_error("pipe failed");
      fd_ = p[0];
      out_fd = p[1];
    }
    std::vector<std::string> argv{PBD_CLI_PATH};
    argv.insert(argv.end(), args.begin(), args.end());
    pid_ = ::fork();
    if (pid_ == 0) {
      if (io == Io::Pty) {
        ::setsid();
        ::ioctl(slave_, TIOCSCTTY, 0);
        ::dup2(slave_, 0);
        ::dup2(slave_, 1);
        ::dup2(slave_, 2);
      } else {
        const int null = ::open("/dev/null", O_RDONLY);
        ::dup2(null, 0);
        ::dup2(out_fd, 1);
        ::dup2(out_fd, 2);
      }
      std::vector<char*> c;
      for (auto& a : argv) c.push_back(a.data());
      c.push_back(nullptr);
      ::execv(c[0], c.data());
      ::_exit(127);
    }
    if (out_fd >= 0) ::close(out_fd);
    reader_ = std::thread([this] {
      char buf[4096];
      while (!stop_) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 20) <= 0) continue;
        const ssize_t n = ::read(fd_, buf, sizeof buf);
        if (n <= 0) {
          if (n < 0 && errno == EINTR) continue;
          break;
        }
        std::lock_guard<std::mutex> l(mu_);
        out_.append(buf, static_cast<size_t>(n));
      }
    });
  }
  ~Child() {
    if (pid_ > 0 && code_ == kRunning) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    stop_ = true;
    if (reader_.joinable()) reader_.join();
    if (fd_ >= 0) ::close(fd_);
    if (slave_ >= 0) ::close(slave_);
  }
  std::string output() {
    std::lock_guard<std::mutex> l(mu_);
    return out_;
  }
  /// Waits until `text` appears in the output after position `from`; returns its end position (npos: not within
  /// the time, a hang guard).
  size_t wait_for(const std::string& text, size_t from = 0, std::chrono::seconds timeout = 30s) {
    size_t at = std::string::npos;
    pbd::test::eventually([&] {
      const std::string o = output();
      at = o.find(text, from);
      return at != std::string::npos;
    }, timeout);
    return at == std::string::npos ? at : at + text.size();
  }
  void key(char c) { ASSERT_EQ(::write(fd_, &c, 1), 1); }
  void signal(int sig) { ::kill(pid_, sig); }
  /// The exit code (128 + signal if killed); kRunning when it did not end in time.
  int wait_exit(std::chrono::seconds timeout = 60s) {
    pbd::test::eventually([&] {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) code_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      return code_ != kRunning;
    }, timeout);
    std::this_thread::sleep_for(100ms);   // the last output
    return code_;
  }
  /// The terminal's local modes as the child left / set them (Pty only).
  tcflag_t lflag() const {
    termios t{};
    ::tcgetattr(slave_, &t);
    return t.c_lflag;
  }
  static constexpr int kRunning = -1000;

private:
  pid_t pid_ = -1;
  int fd_ = -1, slave_ = -1;
  std::thread reader_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::string out_;
  int code_ = kRunning;
};

size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

pbd::Composition one_process(int domain, std::vector<pbd::ComponentInstance> components) {
  pbd::Composition c = pbd::test::local_composition("cli-live-test", domain);
  pbd::test::add_process(c, "host", std::move(components));
  return c;
}

/// Four synthetic 3-D demonstrations of one motion and a train request (the trainer's input).
class DemoProbe : public pbd::Component {
public:
  static void declare(pbd::Declare<DemoProbe>& d) {
    d.type("test_cli_demo_probe", "Demonstrations and a train request for the pbd train --watch test")
        .write("demos", &DemoProbe::demos_out_, "demos/raw", pbd::QosSpec::latched(), "demonstrations")
        .write("request", &DemoProbe::request_out_, "trainer/request", pbd::QosSpec::latched(), "request");
  }
  void publish() {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-0.02, 0.02);
    for (int n = 0; n < 4; ++n) {
      pbd::recorder::Demonstration d;
      d.dataset = "curve";
      d.index = n;
      const double s0[3] = {0.15 + u(rng), 0.10 + u(rng), 0.05 + u(rng)};
      const int N = 150 + 10 * n;
      for (int i = 0; i < N; ++i) {
        const double tau = static_cast<double>(i) / (N - 1), s = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
        d.time_s.push_back(0.01 * i);
        for (int c = 0; c < 3; ++c) d.positions.push_back((1 - s) * (1 - s) * s0[c] + 2 * s * (1 - s) * (0.5 * s0[c] + (c == 2 ? 0.06 : 0)));
        for (int c = 0; c < 3; ++c) d.orientations.push_back(0.0);
        for (int j = 0; j < 6; ++j) d.joints.push_back(0.0);
      }
      demos_out_.write(pbd::lab::to_msg(d));
    }
    pbd::msg::TrainRequest r;
    r.schema_version(pbd::TopicTraits<pbd::msg::TrainRequest>::schema_version);
    r.request_id("curve-1");
    r.dataset("curve");
    r.model_name("curve");
    r.k(2);
    r.max_iterations(6000);   // a fit of half a second or more: many progress periods (0.01 s) while it runs
    r.tolerance(1e-14);
    request_out_.write(r);
  }

private:
  pbd::Output<pbd::msg::Demonstration> demos_out_;
  pbd::Output<pbd::msg::TrainRequest> request_out_;
};
PBD_REGISTER_COMPONENT(DemoProbe)

/// robot/state at 125 Hz (wall timer): a TCP moving on a circle, in freedrive.
class StateProbe : public pbd::Component {
public:
  static void declare(pbd::Declare<StateProbe>& d) {
    d.type("test_cli_state_probe", "robot/state for the pbd teach test")
        .write("state", &StateProbe::state_out_, "robot/state", pbd::QosSpec::state_stream(), "robot state");
  }
  void on_activate() override {
    timer_ = ctx().every(8ms, [this] {
      pbd::msg::RobotState s;
      s.schema_version(pbd::TopicTraits<pbd::msg::RobotState>::schema_version);
      s.robot_id("ur10");
      s.seq(++n_);
      s.controller_time_s(0.008 * static_cast<double>(n_));
      s.stamp_ns(clock().now_ns());
      const double a = 0.5 * s.controller_time_s();
      s.tcp_pose().position().x(0.5 + 0.1 * std::cos(a));
      s.tcp_pose().position().y(0.1 * std::sin(a));
      s.tcp_pose().position().z(0.4);
      for (int i = 0; i < 6; ++i) s.q()[i] = 0.1 * i + 0.05 * a;
      s.freedrive(true);
      s.robot_mode(7);
      s.safety_mode(1);
      state_out_.write(s);
    });
  }
  void on_deactivate() override { ctx().cancel(timer_); }

private:
  pbd::Output<pbd::msg::RobotState> state_out_;
  pbd::TimerId timer_ = 0;
  uint64_t n_ = 0;
};
PBD_REGISTER_COMPONENT(StateProbe)

}  // namespace

TEST(CliLive, TrainWatchShowsTheProgressAndTheModelAndSaysWhenNoTrainerAnswers) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_cli_watch_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  pbd::ComponentInstance probe, pre, tr;
  probe.type = "test_cli_demo_probe";
  probe.name = "probe";
  pre.type = "preprocessor";
  pre.name = "preprocessor";
  pre.params = {{"min_demos", int64_t{3}}, {"debounce_s", 0.2}};
  tr.type = "trainer";
  tr.name = "trainer";
  tr.params = {{"threads", int64_t{1}}, {"model_dir", (dir / "models").string()}, {"progress_period_s", 0.01},
               {"stability", std::string("constraint")}, {"solver", std::string("nlopt:slsqp")}};
  const pbd::Composition c = one_process(46, {probe, pre, tr});
  pbd::ProcessHost host(c, "host", pbd::test::quiet_host_options());
  ASSERT_TRUE(host.start().ok);

  {   // the watch is up (a trainer matched) before the request: it sees the run from the start
    Child watch({"train", "--watch", "curve-1", "--domain", "46", "--wait", "20"}, Child::Io::Pipe);
    ASSERT_NE(watch.wait_for("writer of trainer/progress matched"), std::string::npos) << watch.output();
    dynamic_cast<DemoProbe*>(host.component("probe"))->publish();
    const int rc = watch.wait_exit(120s);
    const std::string o = watch.output();
    std::printf("%s\n", o.c_str());
    ASSERT_EQ(rc, 0) << o;
    EXPECT_NE(o.find("request curve-1: dataset curve, model curve, K 2"), std::string::npos) << o;
    // each report as it comes: the phases in order, the optimiser's iteration (the trainer reports several times a
    // second and on every phase change)
    EXPECT_GE(count(o, "[curve-1] optimising"), 3u) << o;
    EXPECT_LT(o.find("[curve-1] initialising"), o.find("[curve-1] optimising")) << o;
    EXPECT_EQ(o.find("[curve-1] optimising   K 2  iteration 0/"), std::string::npos) << o;
    EXPECT_NE(o.find("cost "), std::string::npos);
    EXPECT_NE(o.find("violation "), std::string::npos);
    EXPECT_NE(o.find("elapsed "), std::string::npos);
    EXPECT_NE(o.find("[curve-1] done"), std::string::npos) << o;
    EXPECT_NE(o.find("model curve published on models/ds: d = 3, K = 2, frame base"), std::string::npos) << o;
    EXPECT_NE(o.find("(stable)"), std::string::npos) << o;
    EXPECT_LT(o.find("[curve-1] done"), o.find("model curve published"));
  }
  {   // after the fact: the request and the model are latched
    Child again({"train", "--watch", "curve-1", "--domain", "46"}, Child::Io::Pipe);
    EXPECT_EQ(again.wait_exit(), 0) << again.output();
    EXPECT_NE(again.output().find("request curve-1 was already done"), std::string::npos) << again.output();
  }
  {   // Ctrl-C while waiting for a request that does not come
    Child wait({"train", "--watch", "nobody-asked", "--domain", "46"}, Child::Io::Pipe);
    ASSERT_NE(wait.wait_for("writer of trainer/progress matched"), std::string::npos) << wait.output();
    wait.signal(SIGINT);
    EXPECT_EQ(wait.wait_exit(), 130) << wait.output();
    EXPECT_NE(wait.output().find("interrupted (Ctrl-C)"), std::string::npos) << wait.output();
  }
  host.shutdown();
  {   // nobody on the domain
    Child none({"train", "--watch", "--domain", "47", "--wait", "0.5"}, Child::Io::Pipe);
    EXPECT_EQ(none.wait_exit(), 1);
    EXPECT_NE(none.output().find("no trainer on domain 47 within 0.5 s (nothing writes trainer/progress)"), std::string::npos)
        << none.output();
  }
  fs::remove_all(dir);
}

TEST(CliLive, InteractiveTeachDrivesTheRecorderThroughAPseudoTerminalAndRestoresIt) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_cli_teach_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  pbd::ComponentInstance state, rec;
  state.type = "test_cli_state_probe";
  state.name = "state";
  rec.type = "demo_recorder";
  rec.name = "recorder";
  rec.params = {{"dataset", std::string("arc")}, {"robot_id", std::string("ur10")}, {"dataset_dir", dir.string()},
                {"min_duration_s", 0.1}, {"max_gap_s", 1.0}};
  const pbd::Composition c = one_process(48, {state, rec});
  pbd::ProcessHost host(c, "host", pbd::test::quiet_host_options());
  ASSERT_TRUE(host.start().ok);

  {
    Child teach({"teach", "--dataset", "arc", "--robot", "ur10", "--domain", "48"}, Child::Io::Pty);
    size_t at = teach.wait_for("recorder matched");
    ASSERT_NE(at, std::string::npos) << teach.output();
    ASSERT_NE(teach.wait_for("freedrive on", 0), std::string::npos) << teach.output();   // the state stream, live
    EXPECT_EQ(teach.lflag() & (ICANON | ECHO), 0u) << "raw mode while it runs";
    for (int n = 0; n < 2; ++n) {   // two demonstrations: r starts, r stops (the recorder saves at once)
      teach.key('r');
      at = teach.wait_for("> start sent", at);
      ASSERT_NE(at, std::string::npos) << teach.output();
      ASSERT_NE(teach.wait_for("RECORDING", at), std::string::npos) << teach.output();
      std::this_thread::sleep_for(400ms);
      teach.key('r');
      at = teach.wait_for("> stop sent", at);
      ASSERT_NE(at, std::string::npos) << teach.output();
      at = teach.wait_for("arc demo " + std::to_string(n) + ": ", at);
      ASSERT_NE(at, std::string::npos) << teach.output();
      ASSERT_NE(teach.wait_for(std::to_string(n + 1) + (n ? " demos" : " demo") + " on demos/raw", at), std::string::npos)
          << teach.output();
    }
    EXPECT_TRUE(fs::exists(dir / "arc" / "demo_0000.csv"));
    EXPECT_TRUE(fs::exists(dir / "arc" / "demo_0001.csv"));
    teach.key('d');   // discard the last one: withdrawn from demos/raw
    at = teach.wait_for("> discard sent", at);
    ASSERT_NE(at, std::string::npos) << teach.output();
    at = teach.wait_for("arc demo 1 withdrawn", at);
    ASSERT_NE(at, std::string::npos) << teach.output();
    ASSERT_NE(teach.wait_for("1 demo on demos/raw", at), std::string::npos) << teach.output();
    teach.key('x');   // an unknown key does nothing
    teach.key('q');
    EXPECT_EQ(teach.wait_exit(), 0) << teach.output();
    EXPECT_NE(teach.output().find("quit"), std::string::npos);
    EXPECT_EQ(teach.lflag() & (ICANON | ECHO), static_cast<tcflag_t>(ICANON | ECHO)) << "terminal restored after q";
  }
  {   // a signal: the same way out, the terminal restored
    Child teach({"teach", "--domain", "48"}, Child::Io::Pty);
    ASSERT_NE(teach.wait_for("recorder matched"), std::string::npos) << teach.output();
    EXPECT_EQ(teach.lflag() & (ICANON | ECHO), 0u);
    teach.signal(SIGTERM);
    EXPECT_EQ(teach.wait_exit(), 130) << teach.output();
    EXPECT_NE(teach.output().find("interrupted"), std::string::npos) << teach.output();
    EXPECT_EQ(teach.lflag() & (ICANON | ECHO), static_cast<tcflag_t>(ICANON | ECHO)) << "terminal restored after SIGTERM";
  }
  {   // not a terminal
    Child teach({"teach", "--domain", "48"}, Child::Io::Pipe);
    EXPECT_EQ(teach.wait_exit(), 2);
    EXPECT_NE(teach.output().find("stdin is not a terminal"), std::string::npos) << teach.output();
  }
  host.shutdown();
  fs::remove_all(dir);
}
