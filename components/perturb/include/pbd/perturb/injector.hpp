// pbd::perturb — the perturbation injector's core (DDS-free): executions of the executor, when each schedule entry
// fires, the operator's restart after an expected stop, and the recovery figures of every execution.
//
// Fed with the executor's status, the robot's TCP and the demonstrations (all on the composition's clock [ns]); tick()
// says what to do now (fire an entry, start the executor again, put the target back). An execution starts when the
// executor enters CHECKING (an explicit start) other than as a restart after a stop; it runs from its first RUNNING;
// it ends when the executor is stopped after converging (IDLE), when the next execution starts, or at finish().
//
// Figures per execution (ExecutionResult): converged, time to converge from the start of running, time to
// re-converge after the last perturbation ended (after the restart, for an expected stop), the largest deviation
// of the path from the demonstrations (distance to the nearest demonstrated sample), the final error (TCP to the
// target when the executor was stopped after converging) and whether the executor did what the schedule expects:
//   ride_through        never stopped (stale input, latched, error), converged, deviation within max_deviation_m
//   stop_until_started  stopped after the perturbation, never ran again before the restart, the arm still over the
//                       second half of the wait (< still_tolerance_m), converged after the restart
#pragma once

#include "pbd/perturb/schedule.hpp"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace pbd::perturb {

/// The executor's state as the injector needs it (from executor/status).
enum class ExecState { Idle, Checking, Running, Converged, Held, Stale, Latched, Error };

struct ExecutionResult {
  uint32_t execution = 0;
  std::string scenario;                      ///< the entries that fired ("+"-joined), "baseline" if none
  std::vector<std::string> not_fired;        ///< entries of this execution that never fired
  bool converged = false;
  bool stable = false;                       ///< converged in the end, never in error
  bool as_expected = false;                  ///< what the schedule expects happened
  std::string verdict;                       ///< "as expected" or what did not happen
  double time_to_converge_s = kNaN;          ///< from the first RUNNING to the last CONVERGED [s]
  double time_to_reconverge_s = kNaN;        ///< from the end of the last perturbation (or the restart; or its onset
                                             ///< when it lasted until convergence) [s]
  double max_deviation_m = kNaN;             ///< largest distance of the path to the demonstrations [m]
  double max_deviation_baseline_m = kNaN;    ///< largest distance of the path to the baseline's path [m] (the first
                                             ///< execution without perturbations that converged)
  double final_error_m = kNaN;               ///< TCP to target when stopped after converging [m]
  double stopped_motion_m = kNaN;            ///< stop_until_started: TCP motion over the second half of the wait [m]
  double min_separation_m = kNaN;            ///< person scenarios: smallest safety/status min_distance seen [m]
  double speed_at_closest_mps = kNaN;        ///< TCP speed when the separation was smallest [m/s]
  int stops = 0;                             ///< stale input / latched entries
  int restarts = 0;                          ///< operator restarts sent
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

/// What the injector does now.
struct Action {
  /// Fire an entry; Restart the executor; RestoreTarget after a jump; EndExecution: every temporal perturbation ends.
  enum class Type { Fire, Restart, RestoreTarget, EndExecution } type = Type::Fire;
  const Event* event = nullptr;              ///< Fire
  uint32_t execution = 0;
  double execution_time_s = 0;               ///< Fire: since the execution started running [s]
  double progress = 0;                       ///< Fire: toward the target [1]
  Vec3 target{};                             ///< Fire (target_jump): the new target; RestoreTarget: the original
};

struct InjectorOptions {
  double still_tolerance_m = 0.001;          ///< stop_until_started: allowed TCP motion while stopped [m]
};

class Injector {
public:
  explicit Injector(Schedule schedule, InjectorOptions o = {});

  void on_status(int64_t now_ns, ExecState s, const std::vector<double>& target);
  void on_tcp(int64_t now_ns, const Vec3& tcp);
  /// The separation a safety monitor reports (safety/status min_distance [m]; +inf: nobody): the person scenarios'
  /// minimum separation and the TCP speed at that moment (the hook for the safety monitor's scenarios).
  void on_separation(int64_t now_ns, double min_distance_m);
  /// Demonstrated positions (base frame [m]) for the deviation figure; replaces the earlier set.
  void set_demonstrations(std::vector<Vec3> points) { demos_ = std::move(points); }
  /// What is due at `now_ns` (fire entries, restart, restore the target), in order.
  std::vector<Action> tick(int64_t now_ns);
  /// Ends the current execution (shutdown) and returns every result.
  const std::vector<ExecutionResult>& finish(int64_t now_ns);

  const std::vector<ExecutionResult>& results() const { return results_; }
  bool in_execution() const { return active_; }
  uint32_t execution() const { return n_ - 1; }   ///< valid while in_execution()
  const Schedule& schedule() const { return schedule_; }

private:
  struct Fired {
    const Event* e;
    int64_t at_ns;
  };
  void begin(int64_t now_ns);
  void end(int64_t now_ns, bool stopped_after_converging);
  double progress() const;
  double deviation(const Vec3& x) const;

  Schedule schedule_;
  InjectorOptions o_;
  std::vector<Vec3> demos_;
  std::vector<ExecutionResult> results_;
  std::vector<Action> pending_;              // restore-target actions queued by end()

  // the current execution
  bool active_ = false;
  uint32_t n_ = 0;
  ExecState last_ = ExecState::Idle;
  bool running_ = false;                     // RUNNING seen
  int64_t run_start_ns_ = 0, converged_ns_ = 0, stop_ns_ = 0, restart_ns_ = 0, restart_due_ns_ = 0;
  bool converged_ = false, ever_converged_ = false, error_ = false, ran_before_restart_ = false, restart_pending_ = false;
  Vec3 tcp_{}, start_{}, target_{}, original_target_{}, status_target_{};
  bool have_tcp_ = false, have_target_ = false, jumped_ = false;
  double max_dev_ = 0, max_dev_base_ = 0;
  bool have_dev_ = false;
  std::vector<Vec3> path_, baseline_;         // this execution's TCP path; the baseline's
  std::vector<const Event*> due_;
  std::vector<Fired> fired_;
  const Event* stop_event_ = nullptr;
  std::vector<std::pair<int64_t, Vec3>> wait_path_;   // TCP while waiting for the restart
  int stops_ = 0, restarts_ = 0;
  int64_t last_effect_end_ns_ = 0;
  int64_t tcp_ns_ = 0;
  double speed_ = 0;                          // TCP speed from the last two samples [m/s]
  double min_sep_ = ExecutionResult::kNaN, speed_at_min_ = ExecutionResult::kNaN;
};


/// The recovery table (Markdown) and CSV of the results.
std::string results_markdown(const std::vector<ExecutionResult>& rs);
std::string results_csv(const std::vector<ExecutionResult>& rs);

}  // namespace pbd::perturb
