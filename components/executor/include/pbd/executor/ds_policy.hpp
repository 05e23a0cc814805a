// pbd::executor — the DDS-free logic of the DS policy executor: ξ̇ = f(ξ − ξ*) from a learned model
// (pbd::seds::DsEvaluator, the model's own velocity shaping included), turned into a safe velocity command.
//
//   DsPolicy policy(config);                       // throws std::invalid_argument naming a bad parameter
//   policy.set_model(model_file.model, stamp_ns);  // models/ds (setup path: may allocate, throws on a bad model)
//   policy.start();                                // an explicit start (topic or `pbd run start`)
//   Command c = policy.step(input, dt);            // every robot period: never allocates, never throws
//   policy.set_target(xyz) / set_speed_factor(f)   // at run time, allocation-free, false when refused
//
// State machine (State): Idle → (start) → Checking → Running → Converged, and from any moving state to Stopped
// (stop(), stale input, freedrive, a run-time guard, a new model, a failed step) or Latched (protective / safeguard /
// emergency stop of the robot, a fault of the safety monitor). Nothing moves without an explicit start; Stopped and
// Latched stay so until the next start(), which runs the pre-execution check again. A refused check goes back to Idle
// with the reason.
//
// Pre-execution check (Checking; also check_rollout() for a one-off report): the policy is rolled out from the pose
// of the first state after start() with the execution's own speed factor, speed/acceleration limiting and
// orientation hold, for at most check_max_time_s in steps of check_dt_s, check_steps_per_cycle steps per step() call
// (bounded work per period; the command is zero meanwhile). Every step is checked against the workspace box (the TCP
// position), the joint position limits (minus joint_margin), the singularity distances (wrist |sin q5|, elbow
// |sin q3|, shoulder distance [m]) and the joint speed limits (joint_speed_fraction of the arm's); the rollout must
// reach the target within converged_tolerance. Joint limits without IK: a Cartesian rollout is mapped to joint space
// with the damped pseudo-inverse of the Jacobian (pbd::ur::solve_dls) and integrated like the controller's speedl
// (q += qd dt, TCP = FK(q)), so the joints seen are those the robot would pass through from its current
// configuration (the redundancy-free 6-DOF arm has one such path), and near-singular joint speeds show up as speed
// violations. A joint-space model is rolled out in q directly (TCP = FK(q) for the box).
//
// Execution (Running), per step with the state's TCP position x (Cartesian) or joints q (joint space):
//   v = factor · f(x)                       f: the evaluator with the current target (the model's shaping included)
//   v = speed limit (‖v‖ ≤ max_linear_speed, or each |q̇_i| ≤ joint limit by a common factor: direction kept), and
//       the braking envelope ‖v‖ ≤ √(2 a ‖x − target‖): the acceleration limit can always stop at the target (no
//       overshoot from a high-gain field)
//   v = acceleration limit (‖v − v_prev‖ ≤ a·dt; joint space: per joint, common factor)
//   ω = orientation_gain · rotvec(R_hold R_tcpᵀ), limited likewise (Cartesian only; R_hold: set_hold_orientation(),
//       else the orientation at the start of the check)
//   command = s · (v, ω)                    s: safety speed scale, applied last: a drop acts at once; a rise adds
//                                           at most a·dt per period to the command
// The speed limit and the braking envelope scale f by a positive factor (the DS's paths, V still decreases); the
// acceleration limit and the scale's rise only act while the velocity changes fast.
// Converged when ‖x − target‖ ≤ converged_tolerance: the command ramps down to zero at the acceleration limit and
// stays zero (a new target does not move the arm until the next start). Run-time guards while Running: the TCP outside
// the workspace box grown by guard_box_margin, a joint outside its limits, a singularity distance below
// guard_singularity_factor × its check threshold → Stopped with the reason.
//
// Staleness (ages = input.now_ns − the input's stamp, all on the caller's clock): state older than
// max_state_age_s (or none yet), model older than max_model_age_s (0: models never go stale), safety status older
// than max_safety_age_s or missing when safety_required → a zero command at once and Stopped. A fresh safety status
// is followed even when not required; a stale one then counts as absent (scale 1).
//
// Not thread-safe: the adapter calls every method from the component's callbacks (never concurrent).
#pragma once

#include <pbd/seds/ds.hpp>
#include <pbd/seds/types.hpp>
#include <pbd/ur/kinematics.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <string>

namespace pbd::executor {

namespace detail {
struct Rollout;   // the pre-execution check's rollout (ds_policy.cpp)
}

/// What the model's state is and what is commanded.
enum class Space {
  Cartesian,   ///< model on the TCP position (d = 3, m, base frame) → twist (speedl)
  Joint        ///< model on the joint positions (d = 6, rad, frame "joints") → joint velocities (speedj)
};
const char* to_string(Space s);
/// "cartesian" / "joint"; throws std::invalid_argument otherwise.
Space parse_space(const std::string& name);

/// Parameters (the component's, 1:1). Lengths [m], angles [rad], times [s].
struct ExecutorConfig {
  Space space = Space::Cartesian;
  pbd::ur::Model arm = pbd::ur::Model::UR10;
  std::array<double, 6> tcp_offset{};          ///< TCP in the flange frame [m, rotation vector rad] (set_tcp)
  // limits of the command
  double max_linear_speed = 0.25;              ///< [m/s], > 0
  double max_linear_acceleration = 0.5;        ///< [m/s²], > 0; also speedl's `a`
  double max_angular_speed = 0.5;              ///< [rad/s], > 0
  double max_angular_acceleration = 1.0;       ///< [rad/s²], > 0
  double joint_speed_fraction = 0.5;           ///< of the arm's joint speed limits, (0, 1]
  double max_joint_acceleration = 1.0;         ///< [rad/s²], > 0; also speedj's `a`
  double speed_factor = 1.0;                   ///< initial speed factor, (0, max_speed_factor]
  double max_speed_factor = 2.0;               ///< largest factor set_speed_factor accepts, > 0
  double horizon_s = 0.1;                      ///< speedl/speedj `t` of every command (watchdog) [s], > 0
  // orientation hold (Cartesian)
  bool hold_orientation = true;                ///< command ω that holds R_hold; false: ω = 0
  double orientation_gain = 2.0;               ///< [1/s], > 0
  // convergence
  double converged_tolerance = 0.002;          ///< ‖x − target‖ [m or rad], > 0
  double resume_distance = 0.0;                ///< Converged → Running again when pushed farther than this; 0 = never
  // staleness
  double max_state_age_s = 0.05;               ///< > 0
  double max_model_age_s = 0.0;                ///< 0 = off, ≥ 0
  bool safety_required = false;                ///< a safety monitor is in the composition
  double max_safety_age_s = 0.2;               ///< > 0
  // pre-execution check
  std::array<double, 3> workspace_min{-1.3, -1.3, 0.0};   ///< TCP box, base frame [m]
  std::array<double, 3> workspace_max{1.3, 1.3, 1.5};     ///< each > workspace_min
  double joint_margin = 0.05;                  ///< distance kept from the joint position limits [rad], ≥ 0
  double min_wrist = 0.05;                     ///< |sin q5| ≥ this, ≥ 0
  double min_elbow = 0.05;                     ///< |sin q3| ≥ this, ≥ 0
  double min_shoulder = 0.05;                  ///< wrist centre from the base axis plane [m], ≥ 0
  double check_dt_s = 0.01;                    ///< rollout step [s], > 0
  double check_max_time_s = 30.0;              ///< the rollout must converge within this [s], > 0
  int check_steps_per_cycle = 200;             ///< rollout steps per step() while Checking, ≥ 1
  double check_start_tolerance = 0.005;        ///< the arm may move this much during the check [m or rad], > 0
  pbd::ur::DlsOptions dls{};                   ///< damping of the pseudo-inverse in the check
  // run-time guards
  double guard_box_margin = 0.02;              ///< [m], ≥ 0
  double guard_singularity_factor = 0.5;       ///< of min_wrist/min_elbow/min_shoulder, [0, 1]
};
/// Throws std::invalid_argument naming the field, its value and the limit.
void validate(const ExecutorConfig& config);

/// The robot/state fields the executor uses, 1:1.
struct RobotInput {
  int64_t stamp_ns = 0;                        ///< when the state arrived, caller's clock [ns]; 0 = none yet
  std::array<double, 6> tcp_pose{};            ///< RobotState.tcp_pose [m, rad], base frame
  std::array<double, 6> q{};                   ///< RobotState.q [rad]
  int32_t safety_mode = 1;                     ///< RobotState.safety_mode (3 protective, 5 safeguard, 6/7 emergency)
  bool protective_stop = false;                ///< RobotState.protective_stop
  bool freedrive = false;                      ///< RobotState.freedrive
};

/// The safety/status fields the executor uses, 1:1.
struct SafetyInput {
  int64_t stamp_ns = 0;                        ///< when it arrived, caller's clock [ns]; 0 = none yet
  double speed_scale = 1.0;                    ///< SafetyStatus.speed_scale [0, 1] (NaN counts as 0)
  bool sensor_ok = true;                       ///< SafetyStatus.sensor_ok: false is a monitor fault (latches)
};

struct StepInput {
  int64_t now_ns = 0;                          ///< the current time, same clock as the stamps [ns]
  RobotInput state;
  SafetyInput safety;
  int64_t model_stamp_ns = 0;                  ///< when the model was last confirmed (0: the set_model stamp)
};

enum class State { Idle, Checking, Running, Converged, Stopped, Latched };
const char* to_string(State s);

/// Why the executor is not moving (or why a check refused).
enum class Reason {
  None,
  NoModel,
  NotStarted,
  StoppedByRequest,
  StaleState,
  StaleModel,
  StaleSafety,
  ProtectiveStop,       ///< protective / safeguard / emergency stop of the robot (latches)
  SafetyFault,          ///< the safety monitor reports a sensor fault (latches)
  Freedrive,
  ModelReplaced,
  BadInput,             ///< non-finite state or a bad dt
  // check / guard findings
  OutsideWorkspace,
  JointLimit,
  Singularity,
  JointSpeed,
  NoConvergence,
  MovedDuringCheck
};
const char* to_string(Reason r);

/// The result of a pre-execution check.
struct CheckReport {
  bool ok = false;
  Reason reason = Reason::None;
  char detail[256] = {0};                      ///< what failed: step, time, position, value and limit
  int steps = 0;                               ///< rollout steps done
  double time_to_converge = 0;                 ///< predicted [s] (ok only)
  double max_joint_speed_ratio = 0;            ///< largest |q̇_i| / limit_i seen
  double min_wrist = 0, min_elbow = 0, min_shoulder = 0;   ///< smallest singularity distances seen
  double max_linear_speed = 0;                 ///< largest commanded TCP speed [m/s] (Cartesian)
  std::array<double, 3> tcp_min{}, tcp_max{};  ///< bounding box of the predicted TCP path [m]
};

/// One command. publish: the adapter sends it (in Checking, Running, Converged, and once on entering Stopped or
/// Latched, always zero then). Cartesian: `twist`; joint space: `qd`; the other is zero.
struct Command {
  bool publish = false;
  Space space = Space::Cartesian;
  std::array<double, 6> twist{};               ///< [vx, vy, vz, wx, wy, wz] base frame [m/s, rad/s]
  std::array<double, 6> qd{};                  ///< [rad/s]
  double acceleration = 0;                     ///< speedl [m/s²] / speedj [rad/s²] `a`
  double horizon_s = 0;                        ///< speedl / speedj `t` [s]
  State state = State::Idle;
  bool held_by_safety = false;                 ///< Running but the safety scale is 0
  double speed_scale = 1;                      ///< safety scale applied [0, 1]
  double distance_to_target = 0;               ///< ‖x − target‖ [m or rad] (NaN without a model)
  int64_t state_stamp_ns = 0;                  ///< stamp of the state it was computed from
};

/// Status for executor/status (allocation-free view).
struct Status {
  State state = State::Idle;
  Reason reason = Reason::NotStarted;
  const char* detail = "";                     ///< owned by the policy; valid until the next call
  double distance_to_target = 0;
  double commanded_speed = 0;                  ///< ‖v‖ of the last command [m/s] or ‖q̇‖ [rad/s]
  double speed_scale = 1;
  double speed_factor = 1;
  double state_age_s = 0;
  uint64_t commands = 0;                       ///< published commands since construction
};

/// The IDL's ExecutorState values (Execution.idl), for executor/status.
enum class ReportedState { Idle, Running, Converged, HeldBySafety, StaleInput, Error };
const char* to_string(ReportedState s);
/// Idle/Checking → Idle, Running → Running (HeldBySafety while the safety scale is 0), Converged → Converged, Stopped
/// for a stale state, model or safety status → StaleInput, other Stopped → Idle, Latched → Error.
ReportedState reported_state(State state, Reason reason, bool held_by_safety) noexcept;

class DsPolicy {
public:
  explicit DsPolicy(ExecutorConfig config);
  ~DsPolicy();

  const ExecutorConfig& config() const { return cfg_; }

  // ---- setup path (may allocate; not concurrent with step) ----
  /// Installs a model (models/ds). Throws std::invalid_argument for a model that does not fit the space (d, units, frame: a joint model for a Cartesian executor or the other way round, by reason)
  /// or fails validation. A running policy stops (ModelReplaced): a new model needs a new start and check.
  void set_model(const pbd::seds::DsModel& model, int64_t stamp_ns);
  bool has_model() const { return static_cast<bool>(ds_); }
  const pbd::seds::DsEvaluator* evaluator() const { return ds_.get(); }

  // ---- run-time controls (allocation-free, never throw) ----
  /// Explicit start: Idle/Converged/Stopped/Latched → Checking. False (and the reason in status) without a model or
  /// when already Checking/Running.
  bool start() noexcept;
  /// → Stopped (zero command once). Always true.
  bool stop() noexcept;
  /// Moves the attractor (d values). Refused (false) if not finite, wrong size, no model, or (Cartesian) outside the
  /// workspace box. While Checking the check starts over; while Running it is not re-checked (the guards apply).
  bool set_target(const double* target, int size) noexcept;
  /// Speed factor in (0, max_speed_factor]; false otherwise. While Checking the check starts over; while Running the
  /// joint speeds it causes are not re-checked (the limits on the command and the bridge's joint speed check apply).
  bool set_speed_factor(double factor) noexcept;
  /// The orientation to hold [rotation vector, rad, base frame]: the demonstrated one. Without it the orientation
  /// at the start of the check is held. false if not finite.
  bool set_hold_orientation(const std::array<double, 3>& rotvec) noexcept;
  void clear_hold_orientation() noexcept { hold_given_ = false; }

  /// One control period of dt seconds. Never allocates, never throws.
  Command step(const StepInput& input, double dt) noexcept;

  Status status() const noexcept;
  State state() const noexcept { return state_; }
  /// The last finished pre-execution check.
  const CheckReport& last_check() const noexcept { return check_; }
  double speed_factor() const noexcept { return factor_; }

private:
  void enter(State s, Reason r, bool publish_zero) noexcept;
  Command zero(const StepInput& in) const noexcept;
  void begin_check(const RobotInput& state) noexcept;
  bool advance_check(int steps) noexcept;   // true when finished (check_ filled)
  bool guard(const RobotInput& state) noexcept;
  void ramp_down(Command& c, double dt) noexcept;

  ExecutorConfig cfg_;
  const pbd::ur::Arm* arm_ = nullptr;
  std::array<double, 6> joint_speed_max_{};
  std::unique_ptr<pbd::seds::DsEvaluator> ds_;
  int64_t model_stamp_ns_ = 0;
  State state_ = State::Idle;
  Reason reason_ = Reason::NotStarted;
  char detail_[384] = {0};
  bool publish_once_ = false;
  double factor_ = 1;
  bool hold_given_ = false;
  std::array<double, 3> hold_rotvec_{};
  std::array<double, 3> hold_active_{};
  // command memory
  std::array<double, 6> v_prev_{};           // nominal (unscaled) linear/angular or joint velocity
  std::array<double, 6> cmd_prev_{};         // the last command (scaled)
  double scale_eff_ = 0;
  double last_scale_ = 1;
  double last_distance_ = 0;
  double last_speed_ = 0;
  double last_state_age_ = 0;
  uint64_t commands_ = 0;
  // check
  std::unique_ptr<detail::Rollout> rollout_;
  CheckReport check_;
  bool check_started_ = false;
  std::array<double, 6> check_start_x_{};
};

/// The same pre-execution check in one call (bounded: check_max_time_s / check_dt_s steps), for `pbd run check`, a
/// UI or tests. `hold` null: the orientation of `state` is held. Allocation-free once the evaluator exists.
CheckReport check_rollout(const pbd::seds::DsEvaluator& ds, const ExecutorConfig& config, const RobotInput& state,
                          double speed_factor, const std::array<double, 3>* hold = nullptr) noexcept;

}  // namespace pbd::executor
