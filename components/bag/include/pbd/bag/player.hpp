// pbd::bag::Player — the DDS-free core of `pbd replay` and the `mcap_player` component: which recorded topics
// are replayed under which names, and WHEN each recorded sample and each replay-clock tick is due. Time is
// handed in by the caller (a monotonic clock in the runner, a fake one in tests); nothing here sleeps or
// touches DDS. The DDS side (pbd/bag/player_dds.hpp) turns the emitted events into raw writes and ClockTicks.
//
//   pbd::bag::Player p("run.mcap", options);        // throws pbd::bag::Error / pbd::mcap::Error naming file, offset
//   p.start(now);                                   // paused if options.start_paused
//   while (!p.done()) { wait_until(p.next_due(now)); p.poll(now, sink); }
//
// Schedule: replay time r (the recording's log_time timeline) maps to the caller's time m by
//   r = r0 + (m − m0) · rate          (while playing; paused: r stays, resume re-anchors m0 at the resume)
// A sample of log_time t is due at m0 + (t − r0) / rate; samples go out in log_time order (ties: file order).
// Clock: before a sample whose log_time is past the last tick a tick at exactly its log_time is emitted, and
// between samples one every clock_period_s of replay time (grid from the window's start), so timers of a
// `clock: topic` follower run as they did and a sample is handled with the follower's clock at its log_time.
// Loop: after the window's end the next tick is the window's start again — a topic-clock follower re-bases
// (SteppedClock::rebase: every timer and loop deadline moves back by the same amount, nothing fires in a
// burst, nothing is skipped) and sees the recorded samples again with their recorded timing.
#pragma once

#include <pbd/bag/conventions.hpp>
#include <pbd/raw.hpp>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace pbd::mcap {
class Reader;
}

namespace pbd::bag {

/// The topics that move a robot. The player does not publish them unless PlayerOptions::publish_commands:
/// velocity and joint commands (`robot/cmd_*`), the bridge's control (`robot/control`: MOVE_JOINTS,
/// freedrive, START), an executor's start (`executor/control`), the simulated person's hand (`sim/hand`) and
/// perturbations (`perturbation/events`). A name matches with any leading namespace (`lab2/robot/control`);
/// a pattern ending in `*` matches a prefix of the last segments. This list is THE definition (README).
const std::vector<std::string>& command_topic_patterns();
/// True when `topic` (the name the player would publish under, after remapping) moves a robot.
bool is_command_topic(const std::string& topic);

struct PlayerOptions {
  double rate = 1.0;                           ///< replay speed factor, (0, 1000]
  bool loop = false;                           ///< start over at the window's start after its end
  double start_offset_s = 0;                   ///< window start: first message's log_time + this [s], ≥ 0
  double duration_s = 0;                       ///< window length [s] (0: to the last message), ≥ 0
  std::vector<std::string> topics;             ///< recorded topic names to replay (empty: all)
  std::vector<std::string> exclude;            ///< recorded topic names not to replay
  std::map<std::string, std::string> remap;    ///< recorded name → published name
  bool start_paused = false;                   ///< start() leaves it paused (step() / resume())
  bool publish_commands = false;               ///< also publish command topics (is_command_topic)
  double clock_period_s = 0.01;                ///< replay-time period of clock ticks between samples (0: ticks only at samples)
  bool clock = true;                           ///< emit clock ticks at all
  double window_s = 1.0;                       ///< log-time span read (and sorted) at once [s], > 0
};
/// Throws Error naming the field, its value and the limit.
void validate(const PlayerOptions& options);
/// Adds a remapping "FROM:=TO" (the CLI's --remap, the component's `remap` entries) to `options.remap`;
/// throws Error naming the text when it is not one.
void add_remap(PlayerOptions& options, const std::string& spec);

/// A recorded topic that is replayed.
struct ReplayTopic {
  TopicInfo info;                              ///< as recorded (type, keyed, QoS)
  std::string out_topic;                       ///< published under (after remap)
  uint16_t channel_id = 0;                     ///< data channel
  uint16_t instance_channel_id = 0;            ///< keyed topics: its instance channel (0: none in the file)
  uint64_t recorded = 0;                       ///< messages in the file (summary statistics; 0 unknown)
};

/// One thing the sink is asked to do.
struct PlayerEvent {
  enum class Kind { Sample, Clock };
  Kind kind = Kind::Clock;
  int64_t time_ns = 0;                         ///< the replay time (the sample's log_time, or the tick's time)
  const ReplayTopic* topic = nullptr;          ///< Sample
  const raw::Sample* sample = nullptr;         ///< Sample: bytes, kind, key, source_time_ns = publish_time
  uint32_t loop = 0;                           ///< 0 on the first pass, +1 per loop
};

/// Receives the events in order (on the thread that calls poll / step). A false return from sample() is
/// counted (write_failures) and replay goes on.
class PlayerSink {
public:
  virtual ~PlayerSink() = default;
  virtual bool sample(const PlayerEvent& e) = 0;
  virtual void clock(int64_t time_ns) = 0;
};

struct PlayerStats {
  uint64_t samples = 0;                        ///< sample events emitted (data, dispose, unregister)
  uint64_t disposes = 0, unregisters = 0;
  uint64_t ticks = 0;                          ///< clock ticks emitted
  uint32_t loops = 0;                          ///< times it started over
  uint64_t write_failures = 0;                 ///< sink.sample() returned false
  uint64_t unkeyed = 0;                        ///< keyed samples without an instance record or computable key (not written)
};

class Player {
public:
  static constexpr int64_t kNever = std::numeric_limits<int64_t>::max();

  /// Opens the recording and selects the topics. Throws mcap::Error (not MCAP, I/O) or Error: no usable
  /// summary (a killed recorder's file: `pbd bag recover`), bad options, nothing left to replay.
  Player(const std::string& path, PlayerOptions options);
  ~Player();
  Player(const Player&) = delete;
  Player& operator=(const Player&) = delete;

  const PlayerOptions& options() const { return opt_; }
  const std::string& path() const { return path_; }
  const std::vector<ReplayTopic>& topics() const { return topics_; }   ///< replayed, in channel id order
  /// Recorded topics not replayed, each with why ("`robot/cmd_twist`: command topic (publish_commands)").
  const std::vector<std::string>& skipped() const { return skipped_; }
  int64_t window_begin_ns() const { return begin_; }   ///< replay window [begin, end) of log_time
  int64_t window_end_ns() const { return end_; }

  /// Starts the schedule at caller time `now` (paused when start_paused).
  void start(int64_t now_ns);
  void pause(int64_t now_ns);
  void resume(int64_t now_ns);
  bool paused() const { return paused_; }
  /// Paused: emits the next sample now (with its clock tick before it) and stays paused; false when done.
  bool step(int64_t now_ns, PlayerSink& sink);
  /// Caller time at which the next event is due (kNever while paused or when done).
  int64_t next_due() const;
  /// Emits every event due at or before `now` (at most max_events), in order; returns how many. Reading
  /// errors of the file (a corrupt chunk) throw mcap::Error naming the offset — the replay is over then (done()).
  size_t poll(int64_t now_ns, PlayerSink& sink, size_t max_events = SIZE_MAX);
  bool done() const { return done_; }
  /// The replay time now (the last tick while paused).
  int64_t replay_time(int64_t now_ns) const;
  /// The last tick emitted (0 before the first).
  int64_t last_tick() const { return last_tick_; }
  const PlayerStats& stats() const { return stats_; }

private:
  struct Pending {
    int64_t log_time = 0;
    uint64_t order = 0;                        ///< read order (ties)
    const ReplayTopic* topic = nullptr;
    raw::Sample sample;
  };
  bool fill();                                 // reads the next window(s) until a sample is pending or the end
  void rewind();
  int64_t next_time() const;                   // replay time of the next event (kNever: end of pass)
  void emit_next(PlayerSink& sink);            // the next event (tick, sample or the end of the pass)
  void tick(int64_t t, PlayerSink& sink);
  bool end_pass();                             // true: looped (rewound)

  std::string path_;
  PlayerOptions opt_;
  std::unique_ptr<mcap::Reader> reader_;
  std::vector<ReplayTopic> topics_;
  std::vector<std::string> skipped_;
  std::vector<std::string> read_topics_;       // data + instance channel topics passed to the reader
  std::map<uint16_t, size_t> by_channel_;      // data channel → topics_ index
  std::map<uint16_t, size_t> by_instance_;     // instance channel → topics_ index
  raw::KeyFunction key_fn_;
  int64_t begin_ = 0, end_ = 0;
  int64_t read_until_ = 0;                     // log_time up to which windows were read
  std::deque<Pending> pending_;
  int64_t next_grid_ = 0;                      // next periodic tick
  int64_t last_tick_ = 0;
  int64_t last_sample_ = 0;
  bool ticked_ = false;                        // a tick was emitted in this pass
  bool started_ = false, paused_ = false, done_ = false;
  int64_t r0_ = 0, m0_ = 0;                    // schedule anchor
  uint32_t loop_ = 0;
  PlayerStats stats_;
};

}  // namespace pbd::bag
