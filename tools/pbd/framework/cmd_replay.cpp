// pbd replay FILE — replays a recording (pbd::bag::Replay: raw writers with the recorded types, QoS and
// instances) and publishes the replay clock for `clock: topic` processes. Command topics (robot/cmd_*,
// robot/control, executor/control, ...: pbd::bag::command_topic_patterns) only with --publish-commands.
#include "common.hpp"

#include <pbd/bag/player_dds.hpp>
#include <pbd/mcap/mcap.hpp>
#include <pbd/runtime.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <poll.h>
#include <sstream>
#include <thread>
#include <unistd.h>

namespace {

std::atomic<bool> g_stop{false};
void on_stop(int) { g_stop = true; }

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{
    "replay", "replay a recording (MCAP) onto the domain, with the replay clock for `clock: topic` processes",
    "  pbd replay FILE [options] [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
    "    --rate F             speed factor (default 1; 2 = twice as fast)\n"
    "    --loop               start over after the end (a clock follower's time goes back to the start once)\n"
    "    --start S            skip the first S seconds of the recording\n"
    "    --duration S         replay S seconds only\n"
    "    --topics A,B         replay only these recorded topics;  --exclude A,B  all but these\n"
    "    --remap FROM:=TO     publish recorded topic FROM as TO (repeatable)\n"
    "    --paused             start paused; on stdin: s (or Enter) = step one sample, p = pause/resume, q = quit\n"
    "    --publish-commands   also publish topics that move a robot (robot/cmd_*, robot/control, executor/control,\n"
    "                         sim/hand, perturbation/events); without it they are never published\n"
    "    --no-clock           publish no replay clock;  --clock-topic T (default system/clock)\n"
    "    --clock-period S     replay-time period of clock ticks between samples (default 0.01)\n"
    "    --no-lockstep        ticks do not wait for the followers' acknowledgements\n"
    "    --wait-readers S     before playing, wait up to S seconds for a reader of every replayed topic\n"
    "    --quiet              no progress lines",
    &run};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> v;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');) {
    if (!x.empty()) v.push_back(x);
  }
  return v;
}

int run(const pbd::cli::Args& all) {
  pbd::inspect::Target target;
  pbd::cli::Args args;
  int rc = 0;
  if (!pbd::cli::fw::target_options(cmd, all, target, args, rc)) return rc;
  pbd::bag::ReplayOptions o;
  std::string file, clock_topic = "system/clock";
  bool clock = true, quiet = false;
  try {
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      auto number = [&](double& out, bool positive) {
        auto v = pbd::cli::fw::value(cmd, args, i, rc);
        if (!v) return false;
        if (!pbd::cli::fw::to_double(*v, out) || (positive ? !(out > 0) : !(out >= 0))) {
          rc = pbd::cli::usage_error(cmd, a + " needs a number " + (positive ? "> 0" : ">= 0") + ", got " + *v);
          return false;
        }
        return true;
      };
      auto text = [&](std::string& out) {
        auto v = pbd::cli::fw::value(cmd, args, i, rc);
        if (v) out = *v;
        return v.has_value();
      };
      std::string t;
      if (a == "--rate") {
        if (!number(o.player.rate, true)) return rc;
      } else if (a == "--loop") {
        o.player.loop = true;
      } else if (a == "--start") {
        if (!number(o.player.start_offset_s, false)) return rc;
      } else if (a == "--duration") {
        if (!number(o.player.duration_s, true)) return rc;
      } else if (a == "--topics") {
        if (!text(t)) return rc;
        o.player.topics = split(t);
      } else if (a == "--exclude") {
        if (!text(t)) return rc;
        o.player.exclude = split(t);
      } else if (a == "--remap") {
        if (!text(t)) return rc;
        pbd::bag::add_remap(o.player, t);
      } else if (a == "--paused") {
        o.player.start_paused = true;
      } else if (a == "--publish-commands") {
        o.player.publish_commands = true;
      } else if (a == "--no-clock") {
        clock = false;
      } else if (a == "--clock-topic") {
        if (!text(clock_topic)) return rc;
      } else if (a == "--clock-period") {
        if (!number(o.player.clock_period_s, false)) return rc;
      } else if (a == "--no-lockstep") {
        o.lockstep = false;
      } else if (a == "--wait-readers") {
        if (!number(o.wait_readers_s, false)) return rc;
      } else if (a == "--quiet") {
        quiet = true;
      } else if (!a.empty() && a[0] == '-') {
        return pbd::cli::usage_error(cmd, "unknown option " + a);
      } else if (file.empty()) {
        file = a;
      } else {
        return pbd::cli::usage_error(cmd, "one FILE only");
      }
    }
    if (file.empty()) return pbd::cli::usage_error(cmd, "FILE is required");
    pbd::bag::validate(o.player);
  } catch (const pbd::bag::Error& e) {
    return pbd::cli::usage_error(cmd, e.what());
  }
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  try {
    pbd::raw::Domain domain(target.composition, target.machine, "pbd-replay", false);
    std::unique_ptr<pbd::ClockPublisher> clk;
    if (clock) clk = std::make_unique<pbd::ClockPublisher>(domain.participant(), "player", clock_topic);
    pbd::bag::Replay replay(domain, clk.get(), file, o, [](const std::string& l) { std::cerr << "pbd replay: " << l << "\n"; });
    const pbd::bag::Player& p = replay.player();
    if (!quiet) {
      std::cout << "replaying " << file << " on " << target.describe() << ": " << p.topics().size() << " topic"
                << (p.topics().size() == 1 ? "" : "s") << ", "
                << static_cast<double>(p.window_end_ns() - p.window_begin_ns()) * 1e-9 << " s at rate " << o.player.rate
                << (o.player.loop ? ", looping" : "") << (clk ? ", clock on " + clock_topic : ", no clock") << "\n";
      for (const auto& t : p.topics()) {
        std::cout << "  " << t.info.topic << (t.out_topic != t.info.topic ? " -> " + t.out_topic : std::string()) << "  "
                  << t.info.type << "  " << t.info.qos.describe() << (t.info.keyed ? ", keyed" : "") << "  " << t.recorded
                  << " messages\n";
      }
      for (const auto& s : p.skipped()) std::cout << "  not replayed: " << s << "\n";
    }
    replay.start();
    const bool interactive = o.player.start_paused;
    while (!g_stop && !replay.finished()) {
      if (interactive) {
        pollfd pfd{STDIN_FILENO, POLLIN, 0};
        if (::poll(&pfd, 1, 100) > 0) {
          std::string line;
          if (!std::getline(std::cin, line)) break;
          if (line.empty() || line == "s") {
            replay.step();
          } else if (line == "p") {
            replay.paused() ? replay.resume() : replay.pause();
          } else if (line == "q") {
            break;
          }
        }
      } else {
        replay.wait_finished(std::chrono::milliseconds(100));
      }
    }
    replay.stop();
    const auto st = replay.stats();
    if (!quiet) {
      std::cout << st.samples << " samples (" << st.disposes << " disposes, " << st.unregisters << " unregisters), "
                << st.ticks << " clock ticks, " << st.loops << " loops";
      if (clk) std::cout << ", " << clk->timeouts() << " lockstep timeouts";
      if (st.write_failures) std::cout << ", " << st.write_failures << " writes refused";
      if (st.unkeyed) std::cout << ", " << st.unkeyed << " keyed samples without a key (not written)";
      std::cout << "\n";
    }
    if (!replay.error().empty()) {
      std::cerr << "pbd replay: " << replay.error() << "\n";
      return 1;
    }
    return 0;
  } catch (const pbd::mcap::Error& e) {
    std::cerr << "pbd replay: " << e.what() << "\n";
  } catch (const pbd::bag::Error& e) {
    std::cerr << "pbd replay: " << e.what() << "\n";
  } catch (const pbd::ConfigError& e) {
    std::cerr << "pbd replay: " << e.what() << "\n";
  }
  return 1;
}

}  // namespace
