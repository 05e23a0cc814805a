// pbd::ursim_component — the simulated UR controller as a component of a composition (`ursim`).
//
// The simulator (pbd::ursim::SimController behind pbd::ursim::Server, the controller's own TCP ports) is the
// lab's hardware: it is switched on when configured and runs on its own thread until cleanup or shutdown,
// whatever the lifecycle of its clients. What only a simulation has goes over DDS:
//   sim/hand            (SimHand)        a person's hand on the tool and the teach button
//   perturbation/events (Perturbation)   PUSH displaces the tool (the perturbation injector)
//   perturbation/holds  (RelayHold)      a relay withheld a sample of this robot: no answer is coming for it
//   sim/ground_truth    (SimGroundTruth) exact state after every control step, for tests and plots
// Time:
//   speed              real-time factor of the simulation when no client is streaming commands
//   wait_for_commands  while a client streams speedl/speedj/... (or RTDE register) commands, every step waits
//                      for the command that answers the last state sent (lockstep: a loaded machine slows the
//                      simulation down instead of deciding the outcome); a client that stops streaming is
//                      waited for once (command_timeout_s of wall time), then the simulation runs at `speed`;
//                      a step whose state a perturbation relay withheld (perturbation/holds) ends its wait
//                      there, so a relay's holes neither stall the lockstep nor let it run free
//   clock              none | publish | lockstep: publish the simulated time on `clock_topic` after every
//                      step, so processes with `clock: topic` follow it; lockstep also waits until every
//                      follower process has run what fell due (pbd::ClockPublisher)
// Measurement:
//   measure_reply_latency  state → command latency at the controller's sockets (pbd::ursim::ReplyLatency: from a
//                      step's state leaving the simulator to the first streaming command read after it, through
//                      whatever the clients do in between), with the simulator's own step jitter as the baseline;
//                      logged at shutdown, and reply_latency() while it runs
#pragma once

#include <pbd/component.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/msg/Simulation.h>
#include <pbd/runtime.hpp>
#include <pbd/ursim/reply_latency.hpp>
#include <pbd/ursim/server.hpp>
#include <pbd/ursim/sim_controller.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace pbd::ursim {

struct UrSimParams {
  std::string robot_id = "ur10";     // name of the simulated robot: key of sim/ground_truth, robot_id of sim/hand
  std::string model = "ur10";        // ur10 (CB3, 3.x, 125 Hz) | ur10e (e-Series, 5.x, 500 Hz)
  std::string address = "127.0.0.1";  // listening IPv4 address of the controller ports
  int64_t port_base = 0;             // added to 29999 and 30001-30004 (several simulators on one machine)
  double speed = 1.0;                // real-time factor while no client streams commands
  bool wait_for_commands = false;    // lockstep with a streaming client (see above)
  double command_timeout_s = 0.2;    // wall time a step waits for a streaming client's next command [s]
  std::string clock = "none";        // none | publish | lockstep
  std::string clock_topic = "system/clock";
  double clock_timeout_s = 1.0;      // lockstep: wall time a tick waits for the followers' acknowledgements [s]
  bool start_running = true;         // powered with brakes released (false: power off, as after boot)
  std::vector<double> initial_q{0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966,
                                -1.5707963267948966, 0};   // initial joint positions [rad]
  double joint_noise_stddev = 0;     // Gaussian noise on the reported actual_q [rad]; ground truth is exact
  int64_t seed = 1;                  // seed of the noise and of URScript's random()
  double protective_stop_unlock_delay_s = 5.0;   // a protective stop unlocks only this long after it happened [s]
  int64_t ground_truth_every = 1;    // publish sim/ground_truth every n-th step (0: never)
  bool measure_reply_latency = false;   // measure state → command latency at the sockets (see above)
};

/// Counters, readable from any thread.
struct UrSimStats {
  uint64_t steps = 0;                ///< control steps taken since the last configure
  double time_s = 0;                 ///< simulated controller time [s]
  uint64_t lockstep_waits = 0;       ///< steps that waited for a streaming client's command
  uint64_t command_timeouts = 0;     ///< waits that ended by command_timeout_s (the client stopped streaming)
  uint64_t withheld_waits = 0;       ///< waits that ended because a relay withheld a sample (perturbation/holds)
  uint64_t relay_holds = 0;          ///< perturbation/holds notes received for this robot
  uint64_t clock_ticks = 0;          ///< ticks published on the clock topic
  uint64_t clock_timeouts = 0;       ///< lockstep ticks that a follower did not acknowledge in time
  uint64_t hand_samples = 0;         ///< sim/hand samples applied
  uint64_t pushes = 0;               ///< perturbation pushes applied
  uint64_t truths = 0;               ///< sim/ground_truth samples written
  std::size_t clients = 0;           ///< clients connected to the controller ports
  bool streaming = false;            ///< wait_for_commands: in lockstep with a streaming client now
};

class UrSim : public pbd::ComponentWith<UrSimParams> {
public:
  static void declare(pbd::Declare<UrSim>& d);

  void on_configure() override;
  void on_cleanup() override;
  void on_shutdown() override;

  UrSimStats stats() const;
  /// The ports the controller listens on (valid after configure).
  Ports ports() const;
  /// measure_reply_latency: the figures so far (nullopt when not measuring). Thread-safe.
  std::optional<ReplyLatency::Summary> reply_latency() const;
  /// Simulated time → stamp [ns since the Unix epoch]: the epoch is the wall time of configure, whole seconds.
  int64_t stamp_of(double controller_time_s) const;

private:
  void start();
  void stop();
  void run();
  void after_step();
  enum class Answer { Command, Withheld, Timeout };
  /// Waits up to `timeout_s` of wall time for a command after the last state, or for a relay's note (one more
  /// than `holds_at_emission`) that it withheld a sample of this robot.
  Answer wait_for_answer(double timeout_s, uint64_t holds_at_emission);

  pbd::Input<pbd::msg::SimHand> hand_in_;
  pbd::Input<pbd::msg::Perturbation> perturbation_in_;
  pbd::Input<pbd::msg::RelayHold> holds_in_;
  pbd::Output<pbd::msg::SimGroundTruth> truth_out_;

  std::unique_ptr<SimController> ctl_;
  std::unique_ptr<Server> server_;
  std::unique_ptr<pbd::ClockPublisher> clock_;
  std::unique_ptr<ReplyLatency> latency_;   // measure_reply_latency (written by the simulation thread, under latency_mu_)
  mutable std::mutex latency_mu_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  int64_t epoch_ns_ = 0;

  // Hand and pushes, from the executor to the simulation thread.
  mutable std::mutex mu_;
  HandInput hand_{};
  bool teach_button_ = false;
  bool hand_dirty_ = false;
  std::vector<Vec3> pushes_;
  Vec3 force_velocity_{};               // a force push: this velocity [m/s] is added to the tool ...
  int64_t force_steps_ = 0;             // ... for this many more control steps
  Ports ports_{};

  // Written by the simulation thread only.
  pbd::msg::SimGroundTruth truth_;
  bool holding_ = false;
  std::atomic<uint64_t> steps_{0}, lockstep_waits_{0}, command_timeouts_{0}, clock_ticks_{0}, clock_timeouts_{0},
      hand_samples_{0}, pushes_applied_{0}, truths_{0};
  std::atomic<uint64_t> time_us_{0};
  std::atomic<uint64_t> relay_holds_{0}, withheld_waits_{0};   // notes received; waits they ended
  std::atomic<std::size_t> clients_{0};
  std::atomic<bool> streaming_{false};
};

}  // namespace pbd::ursim
