// pbd::ursim::ReplyLatency — state → command latency at the simulated controller's sockets.
//
// Per control step: the time from the step's state leaving the simulator (its packages flushed to the client
// sockets) to the first streaming command (speedl/speedj/…, or a changed RTDE input register) that the simulator
// reads after it. So everything a client does between the two — the bridge decoding RTDE, robot/state through DDS,
// the executor, the command back through DDS, the bridge writing speedl — is inside the figure, and nothing of the
// simulator's own stepping is.
//
// Cycles (one per emitted state while a client streams):
//   answered  a command arrived before the next state went out: its latency is counted;
//   missed    no command before the next state (the reply was later than one period, or lost). A reply that
//             comes later is indistinguishable from the reply to the next state, so the first answered cycle
//             right after a miss is `excluded` (not in the percentiles) rather than counted too short;
//   idle      a run of more than `idle_after` unanswered cycles is the client not streaming (before its start,
//             between executions), and so is every cycle before the first answered one: neither counted nor
//             missed. A run of at most `idle_after` after streaming began is missed.
// The step jitter |interval between consecutive emissions − period| is the baseline of the same run: the
// machine's scheduling of the simulator itself.
//
// emitted() and command() never allocate or throw (the simulator's loop calls them): storage is preallocated
// for `capacity` cycles, further ones are counted (`dropped`) but not stored. summary() sorts (allocates).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbd::ursim {

class ReplyLatency {
public:
  /// period_s: the controller period [s] (> 0); capacity: cycles stored (≥ 1); idle_after: see above (≥ 1).
  /// Throws std::invalid_argument naming the field, value and limit.
  ReplyLatency(double period_s, std::size_t capacity, std::size_t idle_after = 25);

  /// The states of one step went out at t_s (monotonic clock) [s].
  void emitted(double t_s) noexcept;
  /// A streaming command newer than the last emitted state arrived at t_s [s]; later commands of the same cycle
  /// are ignored.
  void command(double t_s) noexcept;

  struct Summary {
    uint64_t answered = 0;        ///< cycles whose latency is counted (in the percentiles)
    uint64_t missed = 0;          ///< cycles without a command before the next state, while streaming
    uint64_t excluded = 0;        ///< answered cycles right after a miss (possibly the late reply)
    uint64_t idle = 0;            ///< unanswered cycles while no client streamed
    uint64_t dropped = 0;         ///< answered cycles beyond the capacity (counted, not stored)
    double p50_us = 0, p99_us = 0, max_us = 0;             ///< latency of the counted cycles [µs]
    double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;   ///< simulator step jitter [µs]
    uint64_t steps = 0;           ///< emissions seen
  };
  /// The figures so far (the last cycle, still open, is not in them).
  Summary summary() const;

private:
  void close_cycle() noexcept;

  double period_s_;
  std::size_t idle_after_;
  std::vector<double> latency_s_;   // reserved to capacity
  std::vector<double> jitter_s_;    // reserved to capacity
  std::size_t capacity_;
  double last_emit_s_ = -1;         // emission time of the open cycle (-1: none yet)
  double reply_s_ = -1;             // first command of the open cycle (-1: none)
  std::size_t unanswered_run_ = 0;  // consecutive unanswered cycles just closed
  bool streamed_ = false;           // some cycle was answered (unanswered cycles before it are idle)
  uint64_t answered_ = 0, missed_ = 0, excluded_ = 0, idle_ = 0, dropped_ = 0, steps_ = 0;
};

}  // namespace pbd::ursim
