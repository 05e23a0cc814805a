// pbd::bag::Replay — the DDS side of the MCAP player: a pbd::bag::Player (player.hpp) run on its own thread
// against the monotonic clock, its samples written with pbd::raw writers created with the recorded type
// names and QoS (keyed topics as the recorded instances, disposes and unregisters replayed), its clock
// ticks published with a pbd::ClockPublisher (lockstep: each tick waits for every `clock: topic` follower's
// acknowledgement, as under the simulator). Used by `pbd replay` and the `mcap_player` component.
//
//   pbd::raw::Domain domain(composition, machine, "pbd-replay");
//   pbd::ClockPublisher clock(domain.participant(), "player");        // or ctx().make_clock_publisher()
//   pbd::bag::Replay replay(domain, &clock, "run.mcap", options);     // opens the file, creates the writers
//   replay.start();  ...  replay.wait_finished(timeout);  replay.stop();
//
// Source timestamps: each sample is written with its recorded publish_time (the followers' clock runs on the
// recording's timeline, so the two agree), except on topics with a lifespan, which are stamped now (an old
// source timestamp would expire them on arrival).
// History: writers keep the last `history_depth` samples; transient-local ones `latched_depth` per instance
// (the project's latched QoS keeps one), which is what a late joiner receives.
#pragma once

#include <pbd/bag/player.hpp>
#include <pbd/raw.hpp>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace pbd {
class ClockPublisher;
}

namespace pbd::bag {

struct ReplayOptions {
  PlayerOptions player;
  /// Ticks wait for the followers' acknowledgements, and before each tick the reliable writers that wrote since
  /// the last one wait (at most clock_timeout) until their readers acknowledged: a sample published before a
  /// tick has reached its readers when the tick goes out.
  bool lockstep = true;
  std::chrono::milliseconds clock_timeout{2000}; ///< wall time a lockstep tick waits at most
  double wait_readers_s = 0;                     ///< before playing: until every writer matched a reader, at most this [s]
  int history_depth = 100;                       ///< KEEP_LAST depth of the writers
  int latched_depth = 1;                         ///< ... of transient-local writers (per instance)
  double paused_tick_period_s = 0.1;             ///< paused: the last tick again this often (followers do not warn)
};

class Replay {
public:
  using LogFn = std::function<void(const std::string& line)>;
  /// Opens the file (Player) and creates one writer per replayed topic on `domain`. `clock` null: no clock
  /// ticks (PlayerOptions::clock is then ignored). Throws Error / mcap::Error (the file) or ConfigError (DDS).
  Replay(raw::Domain& domain, ClockPublisher* clock, const std::string& path, ReplayOptions options, LogFn log = {});
  ~Replay();   ///< stops
  Replay(const Replay&) = delete;
  Replay& operator=(const Replay&) = delete;

  /// Plays on its own thread (paused when start_paused). Once only; stop() ends it.
  void start();
  void stop();
  void pause();
  void resume();
  /// Paused: the next sample (with its tick) now. False when not paused or done.
  bool step();
  bool paused() const;
  /// Waits until the replay ended (the file's end without loop, or an error); true when it did.
  bool wait_finished(std::chrono::nanoseconds timeout) const;
  bool finished() const;
  /// The error that ended the replay ("" when none): a damaged chunk names the file and the offset.
  std::string error() const;
  PlayerStats stats() const;
  const Player& player() const { return *player_; }   ///< topics, skipped, window (immutable after construction)
  /// The writer of a replayed topic (by its published name), null when not replayed.
  raw::Writer* writer(const std::string& out_topic) const;

private:
  struct SinkImpl;
  void run();
  raw::Domain& domain_;
  ClockPublisher* clock_;
  ReplayOptions opt_;
  LogFn log_;
  std::unique_ptr<Player> player_;
  std::vector<std::unique_ptr<raw::Writer>> writers_;   // per Player::topics() index
  std::unique_ptr<SinkImpl> sink_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  bool stop_ = false, finished_ = false, started_ = false;
  int steps_ = 0;
  bool pause_req_ = false, resume_req_ = false;
  bool stats_paused_ = false;                 // the player was paused at its last report
  std::string error_;
  PlayerStats stats_;
  std::thread thread_;
};

}  // namespace pbd::bag
