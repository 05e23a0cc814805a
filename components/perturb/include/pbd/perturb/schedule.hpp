// pbd::perturb — the perturbation injector's schedule (issue 10 item 5), DDS-free.
//
// A schedule is a YAML file of perturbation entries, each fired once per execution of the executor (an
// execution starts when the executor enters CHECKING after an explicit start; a restart after a stop belongs to
// the same execution), at a time since the execution started running or at a progress toward the target:
//
//   name: recovery                  # optional
//   events:
//     - name: push_mid              # unique; names the rows of the recovery table
//       kind: push                  # push | force | target_jump | delay | jitter | drop | stall | person
//       execution: 1                # only in this execution (0 = the first); omitted: in every execution
//       at: { progress: 0.5 }       # or { time_s: 0.8 }: since the execution started running [s]
//       displacement: [0, 0.03, 0]  # push: step of the TCP [m], base frame
//       expect: ride_through        # ride_through (default) | stop_until_started
//       max_deviation_m: 0.05       # ride_through: the run's largest deviation from the demonstrations must stay below
//
// Kinds and their fields (every other field is refused, naming the line):
//   push         displacement [m] (3 values)
//   force        velocity [m/s] (3 values), duration_s > 0: the tool is pushed at this velocity for that long
//   target_jump  offset [m] (3 values): added to the attractor on task/target (restored when the execution ends)
//   delay        topic, delay_s > 0, duration_s > 0
//   jitter       topic, delay_s >= 0, jitter_s > 0, duration_s > 0, seed
//   drop         topic, probability in (0, 1], duration_s > 0, seed
//   stall        topic, duration_s > 0 (the sender goes silent)
//   stop_until_started also takes restart_after_s (default 1): the operator (the injector) starts the executor
//   again that long after it stopped; until then the arm must stay still.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace pbd::perturb {

/// A bad schedule: the message names the file, line and key ("recovery.yaml:12: events[2].delay_s: ...").
class ScheduleError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

enum class Kind { Push, Force, TargetJump, Delay, Jitter, Drop, Stall, Person };
const char* to_string(Kind k);   ///< "push", "force", ...
bool is_temporal(Kind k);        ///< delay, jitter, drop, stall: applied by a relay on `topic`

enum class Expect { RideThrough, StopUntilStarted };
const char* to_string(Expect e);   ///< "ride_through", "stop_until_started"

using Vec3 = std::array<double, 3>;

/// One schedule entry.
struct Event {
  std::string name;                    ///< unique within the schedule
  Kind kind = Kind::Push;
  std::optional<uint32_t> execution;   ///< only in this execution; empty: every execution
  std::optional<double> at_time_s;     ///< fire this long after the execution started running [s]
  std::optional<double> at_progress;   ///< or at this progress toward the target, in [0, 1)
  Vec3 displacement{};                 ///< push [m]
  Vec3 velocity{};                     ///< force [m/s]
  Vec3 offset{};                       ///< target_jump [m]
  std::string topic;                   ///< temporal: the relayed topic (logical name, e.g. "robot/state")
  double delay_s = 0;                  ///< delay, jitter [s]
  double jitter_s = 0;                 ///< jitter [s]
  double probability = 0;              ///< drop [0, 1]
  double duration_s = 0;               ///< force, temporal [s]
  uint64_t seed = 1;                   ///< jitter, drop
  Expect expect = Expect::RideThrough;
  std::optional<double> max_deviation_m;   ///< ride_through bound [m]
  double restart_after_s = 1.0;        ///< stop_until_started: the operator's restart [s]
  int line = 0;                        ///< line in the schedule file (1-based; 0: unknown)
};

struct Schedule {
  std::string name;
  std::string file;                    ///< where it was read from (messages)
  std::vector<Event> events;
  /// The events that apply to execution `n` (in file order).
  std::vector<const Event*> for_execution(uint32_t n) const;
  /// The relayed topics the schedule names (sorted, unique).
  std::vector<std::string> topics() const;
};

/// Parses schedule text; `file` names it in errors. Throws ScheduleError naming file, line and key.
Schedule parse_schedule(const std::string& text, const std::string& file = "<schedule>");
/// Reads and parses a file. Throws ScheduleError (also when it cannot be read, naming it).
Schedule load_schedule(const std::string& path);

}  // namespace pbd::perturb
