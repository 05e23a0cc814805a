// pbd_bench_rt — the state→command hop: a "robot" side publishes pbd::msg::RobotState on robot/state, a
// "controller" side answers every state with a pbd::msg::TwistCommand on robot/cmd_twist that echoes the
// state's seq and stamp; the robot side measures the round trip (steady clock, write → reply delivered).
// Two implementations of both sides, measured in the same run:
//   bare     plain Fast DDS calls (DomainParticipant, DataWriter, DataReader; same QoS as the runtime ports)
//   runtime  two components declared with the pbd component API and hosted by pbd::ProcessHost
#pragma once

#include <pbd/msg/all.hpp>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pbd::bench {

struct Stats {
  size_t samples = 0;       ///< round trips measured (after warm-up)
  size_t lost = 0;          ///< pings without a reply within the reply timeout (re-sent as the next seq)
  double median_us = 0, p99_us = 0, worst_us = 0, mean_us = 0;
  bool ok = false;
  std::string error;        ///< why `ok` is false
};

/// Median, 99th percentile (nearest rank), worst and mean of round trips in microseconds.
Stats summarize(std::vector<double> rtt_us, size_t lost);
std::string to_line(const Stats& s);        ///< "RESULT ok samples lost median p99 worst mean" (child → parent)
Stats from_line(const std::string& text);   ///< parses the last RESULT line of a child's output

struct PingOptions {
  int domain = 225;
  size_t samples = 10000;
  size_t warmup = 1000;
  std::chrono::milliseconds reply_timeout{200};   ///< a ping without a reply after this is counted lost
  std::chrono::milliseconds match_timeout{15000}; ///< discovery bound
  bool inline_delivery = false;   ///< runtime side: inputs declared .inline_delivery() (else queued, the default)
};

/// A RobotState with realistic content (RTDE-like values, robot id "ur10") for sample `seq`.
void fill_state(msg::RobotState& s, uint64_t seq, int64_t stamp_ns);
/// The controller's answer to a state: a proportional twist towards a fixed target, echoing seq and stamp.
void answer(const msg::RobotState& s, msg::TwistCommand& c);
int64_t wall_ns();

// --- DDS-Security rows (security_side.cpp) -------------------------------------------------------------
/// The runtime side's composition text (with `security:` when $PBD_BENCH_SECURITY / $PBD_BENCH_KEYSTORE are set).
std::string bench_composition_yaml(int domain, bool together);
/// Makes a keystore in `dir` for both runtime compositions of `domain` with the current environment's mode.
void make_bench_keys(int domain, const std::string& dir);
/// Discovery time [ms] of two participants of the two-process composition (identities robot and controller),
/// a writer and a reader of robot/cmd_twist: from creating both to both matched; `runs` times.
std::vector<double> discovery_ms(int domain, int runs);

inline constexpr const char* kStateTopic = "robot/state";
inline constexpr const char* kCommandTopic = "robot/cmd_twist";

// --- bare Fast DDS ---------------------------------------------------------------------------------
Stats bare_ping(const PingOptions& o);                       ///< robot side only
void bare_respond(int domain, const std::atomic<bool>& stop); ///< controller side only, until stop
Stats bare_same_process(const PingOptions& o);               ///< both sides on one participant

// --- the component runtime -------------------------------------------------------------------------
Stats runtime_ping(const PingOptions& o);
void runtime_respond(int domain, const std::atomic<bool>& stop, bool inline_delivery);
Stats runtime_same_process(const PingOptions& o);            ///< both components in one ProcessHost

}  // namespace pbd::bench
