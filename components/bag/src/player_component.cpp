// The `mcap_player` component: replays a recording (pbd::bag::Replay) while active, paused while inactive.
// Its topics are the recording's (type names and QoS as recorded), so none is declared here; it owns the
// replay clock of the composition's `clock: topic` processes when `clock` is publish or lockstep (its own
// process must then run `clock: system`, like the simulator's). The replayed topics are written on a
// participant of its own (pbd::raw::own_domain: the process's domain, discovery mode and transports; or, with
// `domain` >= 0, that DDS domain with multicast discovery); the clock is on the process's participant.
#include <pbd/bag/player_dds.hpp>
#include <pbd/component.hpp>
#include <pbd/inspect.hpp>
#include <pbd/runtime.hpp>

#include <memory>

namespace pbd::bag {

struct McapPlayerParams {
  std::string file;
  double rate = 1.0;
  bool loop = false;
  double start_offset_s = 0;
  double duration_s = 0;
  std::vector<std::string> topics;
  std::vector<std::string> exclude;
  std::vector<std::string> remap;
  bool start_paused = false;
  bool publish_commands = false;
  std::string clock = "lockstep";
  std::string clock_topic = "system/clock";
  double clock_period_s = 0.01;
  double clock_timeout_s = 2.0;
  int64_t domain = -1;
  double wait_readers_s = 0;
};

class McapPlayer : public pbd::ComponentWith<McapPlayerParams> {
public:
  static void declare(pbd::Declare<McapPlayer>& d) {
    d.type("mcap_player", "Replays an MCAP recording (types, QoS and instances as recorded) while active, with the "
                          "replay clock for `clock: topic` processes; robot command topics only when allowed")
        .param("file", &Params::file, "the recording (.mcap)")
        .param("rate", &Params::rate, "1", 0.001, 1000.0, "replay speed factor")
        .param("loop", &Params::loop, "start over after the end (clock followers re-base: no burst)")
        .param("start_offset_s", &Params::start_offset_s, "s", 0.0, 1.0e9, "skip this much of the recording")
        .param("duration_s", &Params::duration_s, "s", 0.0, 1.0e9, "replay this long (0: to the end)")
        .param("topics", &Params::topics, "recorded topics to replay (empty: all)")
        .param("exclude", &Params::exclude, "recorded topics not to replay")
        .param("remap", &Params::remap, "FROM:=TO entries: recorded topic FROM published as TO")
        .param("start_paused", &Params::start_paused, "activate paused (nothing is published until resumed)")
        .param("publish_commands", &Params::publish_commands,
               "also publish robot command topics (robot/cmd_*, robot/control, executor/control, sim/hand, "
               "perturbation/events); false: never")
        .choice("clock", &Params::clock, {"none", "publish", "lockstep"},
                "publish the replay clock for `clock: topic` processes (lockstep: wait for their acknowledgements)")
        .param("clock_topic", &Params::clock_topic, "topic of the replay clock")
        .param("clock_period_s", &Params::clock_period_s, "s", 0.0, 10.0, "replay-time period of ticks between samples")
        .param("clock_timeout_s", &Params::clock_timeout_s, "s", 0.001, 60.0, "lockstep: wall time a tick waits at most")
        .param("domain", &Params::domain, "1", -1.0, 232.0,
               "DDS domain of the replayed topics (-1: the process's, with the composition's discovery; "
               ">= 0: that domain, multicast discovery)")
        .param("wait_readers_s", &Params::wait_readers_s, "s", 0.0, 600.0,
               "before playing, wait up to this long for a reader of every replayed topic");
  }

  void on_configure() override {
    const Params& p = params();
    if (p.clock != "none" && clock().kind() == pbd::ClockKind::Topic) {
      throw std::invalid_argument("clock = " + p.clock + ": the player is the clock, its process must run `clock: system`");
    }
    if (p.file.empty()) throw std::invalid_argument("file: the recording to replay is required");
    ReplayOptions o;
    o.player.rate = p.rate;
    o.player.loop = p.loop;
    o.player.start_offset_s = p.start_offset_s;
    o.player.duration_s = p.duration_s;
    o.player.topics = p.topics;
    o.player.exclude = p.exclude;
    for (const auto& r : p.remap) add_remap(o.player, r);
    o.player.start_paused = p.start_paused;
    o.player.publish_commands = p.publish_commands;
    o.player.clock_period_s = p.clock_period_s;
    o.lockstep = p.clock == "lockstep";
    o.clock_timeout = std::chrono::milliseconds(static_cast<int64_t>(p.clock_timeout_s * 1000 + 0.5));
    o.wait_readers_s = p.wait_readers_s;
    if (p.domain >= 0) {
      domain_ = std::make_shared<raw::Domain>(pbd::inspect::domain_target(static_cast<int>(p.domain)).composition, "",
                                              "mcap_player/" + ctx().name(), false);
    } else {
      domain_ = raw::own_domain(ctx(), "mcap_player/" + ctx().name());
    }
    if (p.clock != "none") clock_ = ctx().make_clock_publisher(p.clock_topic, "player/" + ctx().name());
    replay_ = std::make_unique<Replay>(*domain_, clock_.get(), p.file, o, [this](const std::string& l) { log().warn(l); });
    const Player& pl = replay_->player();
    log().info(p.file + ": " + std::to_string(pl.topics().size()) + " topics, " +
               std::to_string(static_cast<double>(pl.window_end_ns() - pl.window_begin_ns()) * 1e-9) + " s at rate " +
               std::to_string(p.rate) + (p.clock != "none" ? "; " + p.clock + " clock on " + p.clock_topic : ""));
    for (const auto& s : pl.skipped()) log().info("not replayed: " + s);
  }

  void on_activate() override {
    if (!started_) {
      replay_->start();
      started_ = true;
    } else if (!params().start_paused) {
      replay_->resume();
    }
    watch_ = ctx().every(std::chrono::milliseconds(200), [this] {
      if (reported_ || !replay_->finished()) return;
      reported_ = true;
      const auto st = replay_->stats();
      if (!replay_->error().empty()) {
        ctx().fail("replay of " + params().file + " stopped: " + replay_->error());
        return;
      }
      log().info("replay finished: " + std::to_string(st.samples) + " samples, " + std::to_string(st.ticks) +
                 " clock ticks, " + std::to_string(st.loops) + " loops");
    });
  }
  void on_deactivate() override {
    if (replay_) replay_->pause();
  }
  void on_cleanup() override { release(); }
  void on_shutdown() override { release(); }

private:
  void release() {
    replay_.reset();
    clock_.reset();
    domain_.reset();
    started_ = reported_ = false;
  }
  std::shared_ptr<raw::Domain> domain_;
  std::unique_ptr<pbd::ClockPublisher> clock_;
  std::unique_ptr<Replay> replay_;
  bool started_ = false, reported_ = false;
  pbd::TimerId watch_ = 0;
};

}  // namespace pbd::bag

PBD_REGISTER_COMPONENT(pbd::bag::McapPlayer)
