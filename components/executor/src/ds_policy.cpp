#include "pbd/executor/ds_policy.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace pbd::executor {

namespace ur = pbd::ur;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

[[noreturn]] void bad(const char* field, double value, const std::string& limit) {
  throw std::invalid_argument(std::string("executor parameter ") + field + " = " + num(value) + ": must be " + limit);
}

void positive(const char* field, double v) {
  if (!(v > 0) || !std::isfinite(v)) bad(field, v, "> 0");
}
void non_negative(const char* field, double v) {
  if (!(v >= 0) || !std::isfinite(v)) bad(field, v, ">= 0");
}

double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

double norm_n(const double* v, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += v[i] * v[i];
  return std::sqrt(s);
}

// ‖v‖ ≤ max (direction kept).
void limit_norm(double* v, int n, double max) {
  const double s = norm_n(v, n);
  if (s > max && s > 0)
    for (int i = 0; i < n; ++i) v[i] *= max / s;
}

// ‖v − prev‖ ≤ max_delta.
void limit_step(double* v, const double* prev, int n, double max_delta) {
  double d[7];
  for (int i = 0; i < n; ++i) d[i] = v[i] - prev[i];
  limit_norm(d, n, max_delta);
  for (int i = 0; i < n; ++i) v[i] = prev[i] + d[i];
}

// Each |v_i| ≤ lim_i by one common factor.
void limit_each(double* v, const double* lim, int n) {
  double r = 0;
  for (int i = 0; i < n; ++i) r = std::max(r, std::fabs(v[i]) / lim[i]);
  if (r > 1)
    for (int i = 0; i < n; ++i) v[i] /= r;
}

// Each |v_i − prev_i| ≤ max_delta by one common factor.
void limit_each_step(double* v, const double* prev, int n, double max_delta) {
  double r = 0;
  for (int i = 0; i < n; ++i) r = std::max(r, std::fabs(v[i] - prev[i]) / max_delta);
  if (r > 1)
    for (int i = 0; i < n; ++i) v[i] = prev[i] + (v[i] - prev[i]) / r;
}

bool finite6(const std::array<double, 6>& a) {
  for (double v : a)
    if (!std::isfinite(v)) return false;
  return true;
}

bool latching_safety_mode(int32_t m) { return m == 3 || m == 5 || m == 6 || m == 7; }

double distance_to(const pbd::seds::DsEvaluator& ds, const double* x) {
  double s = 0;
  for (int i = 0; i < ds.dim(); ++i) s += (x[i] - ds.target()[i]) * (x[i] - ds.target()[i]);
  return std::sqrt(s);
}

// The nominal command (before the safety scale) at position x (d values) with TCP rotation R (Cartesian), from the
// previous nominal command `prev` over dt. out: Cartesian [v; ω], joint space q̇.
void nominal_command(const pbd::seds::DsEvaluator& ds, const ExecutorConfig& cfg, const double* joint_max,
                     const double* x, const ur::Mat3& R, const ur::Mat3& R_hold, double factor,
                     const std::array<double, 6>& prev, double dt, std::array<double, 6>& out) {
  const int d = ds.dim();
  double f[pbd::seds::kMaxDim];
  ds.velocity(x, f);
  for (int i = 0; i < d; ++i) f[i] *= factor;
  out.fill(0.0);
  // braking envelope: never faster than what the acceleration limit can stop within the distance left
  const double dist = distance_to(ds, x);
  if (cfg.space == Space::Cartesian) {
    limit_norm(f, 3, std::min(cfg.max_linear_speed, std::sqrt(2.0 * cfg.max_linear_acceleration * dist)));
    limit_step(f, prev.data(), 3, cfg.max_linear_acceleration * dt);
    for (int i = 0; i < 3; ++i) out[i] = f[i];
    double w[3] = {0, 0, 0};
    if (cfg.hold_orientation) {
      const ur::Vec3 e = ur::matrix_to_rotvec(ur::multiply(R_hold, ur::transpose(R)));
      for (int i = 0; i < 3; ++i) w[i] = cfg.orientation_gain * e[i];
      limit_norm(w, 3, cfg.max_angular_speed);
    }
    limit_step(w, prev.data() + 3, 3, cfg.max_angular_acceleration * dt);
    for (int i = 0; i < 3; ++i) out[3 + i] = w[i];
  } else {
    limit_each(f, joint_max, 6);
    limit_norm(f, 6, std::sqrt(2.0 * cfg.max_joint_acceleration * dist));
    limit_each_step(f, prev.data(), 6, cfg.max_joint_acceleration * dt);
    for (int i = 0; i < 6; ++i) out[i] = f[i];
  }
}

double distance(const pbd::seds::DsEvaluator& ds, const double* x) { return distance_to(ds, x); }

}  // namespace

const char* to_string(Space s) { return s == Space::Cartesian ? "cartesian" : "joint"; }

Space parse_space(const std::string& name) {
  if (name == "cartesian") return Space::Cartesian;
  if (name == "joint") return Space::Joint;
  throw std::invalid_argument("executor parameter space = '" + name + "': must be cartesian or joint");
}

const char* to_string(State s) {
  switch (s) {
    case State::Idle: return "idle";
    case State::Checking: return "checking";
    case State::Running: return "running";
    case State::Converged: return "converged";
    case State::Stopped: return "stopped";
    case State::Latched: return "latched";
  }
  return "?";
}

const char* to_string(Reason r) {
  switch (r) {
    case Reason::None: return "none";
    case Reason::NoModel: return "no model";
    case Reason::NotStarted: return "not started";
    case Reason::StoppedByRequest: return "stopped by request";
    case Reason::StaleState: return "stale robot state";
    case Reason::StaleModel: return "stale model";
    case Reason::StaleSafety: return "stale safety status";
    case Reason::ProtectiveStop: return "protective stop";
    case Reason::SafetyFault: return "safety monitor fault";
    case Reason::Freedrive: return "freedrive";
    case Reason::ModelReplaced: return "model replaced";
    case Reason::BadInput: return "bad input";
    case Reason::OutsideWorkspace: return "outside the workspace";
    case Reason::JointLimit: return "joint limit";
    case Reason::Singularity: return "near a singularity";
    case Reason::JointSpeed: return "joint speed limit";
    case Reason::NoConvergence: return "does not converge";
    case Reason::MovedDuringCheck: return "the arm moved during the check";
  }
  return "?";
}

const char* to_string(ReportedState s) {
  switch (s) {
    case ReportedState::Idle: return "EXECUTOR_IDLE";
    case ReportedState::Running: return "EXECUTOR_RUNNING";
    case ReportedState::Converged: return "EXECUTOR_CONVERGED";
    case ReportedState::HeldBySafety: return "EXECUTOR_HELD_BY_SAFETY";
    case ReportedState::StaleInput: return "EXECUTOR_STALE_INPUT";
    case ReportedState::Error: return "EXECUTOR_ERROR";
  }
  return "?";
}

ReportedState reported_state(State state, Reason reason, bool held) noexcept {
  switch (state) {
    case State::Idle:
    case State::Checking: return ReportedState::Idle;
    case State::Running: return held ? ReportedState::HeldBySafety : ReportedState::Running;
    case State::Converged: return ReportedState::Converged;
    case State::Stopped:
      return reason == Reason::StaleState || reason == Reason::StaleModel || reason == Reason::StaleSafety
                 ? ReportedState::StaleInput
                 : ReportedState::Idle;
    case State::Latched: return ReportedState::Error;
  }
  return ReportedState::Error;
}

void validate(const ExecutorConfig& c) {
  positive("max_linear_speed", c.max_linear_speed);
  positive("max_linear_acceleration", c.max_linear_acceleration);
  positive("max_angular_speed", c.max_angular_speed);
  positive("max_angular_acceleration", c.max_angular_acceleration);
  if (!(c.joint_speed_fraction > 0 && c.joint_speed_fraction <= 1)) bad("joint_speed_fraction", c.joint_speed_fraction, "in (0, 1]");
  positive("max_joint_acceleration", c.max_joint_acceleration);
  positive("max_speed_factor", c.max_speed_factor);
  if (!(c.speed_factor > 0 && c.speed_factor <= c.max_speed_factor))
    bad("speed_factor", c.speed_factor, "in (0, max_speed_factor " + num(c.max_speed_factor) + "]");
  positive("horizon_s", c.horizon_s);
  positive("orientation_gain", c.orientation_gain);
  positive("converged_tolerance", c.converged_tolerance);
  non_negative("resume_distance", c.resume_distance);
  if (c.resume_distance > 0 && !(c.resume_distance > c.converged_tolerance))
    bad("resume_distance", c.resume_distance, "0 or > converged_tolerance " + num(c.converged_tolerance));
  positive("max_state_age_s", c.max_state_age_s);
  non_negative("max_model_age_s", c.max_model_age_s);
  positive("max_safety_age_s", c.max_safety_age_s);
  static const char* mins[] = {"workspace_min[0]", "workspace_min[1]", "workspace_min[2]"};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(c.workspace_min[i])) bad(mins[i], c.workspace_min[i], "finite");
    if (!(c.workspace_max[i] > c.workspace_min[i]) || !std::isfinite(c.workspace_max[i]))
      bad(i == 0 ? "workspace_max[0]" : i == 1 ? "workspace_max[1]" : "workspace_max[2]", c.workspace_max[i],
          "> workspace_min " + num(c.workspace_min[i]));
  }
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(c.tcp_offset[i])) bad("tcp_offset", c.tcp_offset[i], "finite");
  non_negative("joint_margin", c.joint_margin);
  non_negative("min_wrist", c.min_wrist);
  non_negative("min_elbow", c.min_elbow);
  non_negative("min_shoulder", c.min_shoulder);
  positive("check_dt_s", c.check_dt_s);
  positive("check_max_time_s", c.check_max_time_s);
  if (c.check_max_time_s / c.check_dt_s > 1e6) bad("check_max_time_s", c.check_max_time_s, "<= 1e6 check_dt_s");
  if (c.check_steps_per_cycle < 1) bad("check_steps_per_cycle", c.check_steps_per_cycle, ">= 1");
  positive("check_start_tolerance", c.check_start_tolerance);
  non_negative("dls.lambda_max", c.dls.lambda_max);
  non_negative("dls.sigma_threshold", c.dls.sigma_threshold);
  non_negative("guard_box_margin", c.guard_box_margin);
  if (!(c.guard_singularity_factor >= 0 && c.guard_singularity_factor <= 1))
    bad("guard_singularity_factor", c.guard_singularity_factor, "in [0, 1]");
}

// ------------------------------------------------------------------------------------------------ rollout

namespace detail {

struct Rollout {
  const pbd::seds::DsEvaluator* ds = nullptr;
  const ExecutorConfig* cfg = nullptr;
  const ur::Arm* arm = nullptr;
  std::array<double, 6> jmax{};
  double factor = 1;
  ur::Vec6 q{};
  ur::Mat3 R_hold{};
  std::array<double, 6> prev{};
  CheckReport rep;
  bool done = false;

  void init(const pbd::seds::DsEvaluator& d, const ExecutorConfig& c, const RobotInput& s, double f,
            const std::array<double, 3>& hold) {
    ds = &d;
    cfg = &c;
    arm = &ur::arm(c.arm);
    for (int i = 0; i < 6; ++i) jmax[i] = arm->limits.speed_max[i] * c.joint_speed_fraction;
    factor = f;
    q = s.q;
    R_hold = ur::rotvec_to_matrix(hold);
    prev.fill(0.0);
    rep = CheckReport{};
    rep.min_wrist = rep.min_elbow = rep.min_shoulder = kInf;
    rep.tcp_min = {kInf, kInf, kInf};
    rep.tcp_max = {-kInf, -kInf, -kInf};
    done = false;
  }

  void finish(bool ok, Reason r) {
    rep.ok = ok;
    rep.reason = r;
    done = true;
  }

  // One rollout step; false when finished.
  bool step() {
    const ExecutorConfig& c = *cfg;
    const double t = rep.steps * c.check_dt_s;
    const ur::Transform tcp = ur::forward_tcp(*arm, q, c.tcp_offset);
    for (int i = 0; i < 3; ++i) {
      rep.tcp_min[i] = std::min(rep.tcp_min[i], tcp.p[i]);
      rep.tcp_max[i] = std::max(rep.tcp_max[i], tcp.p[i]);
    }
    for (int i = 0; i < 3; ++i)
      if (tcp.p[i] < c.workspace_min[i] || tcp.p[i] > c.workspace_max[i]) {
        std::snprintf(rep.detail, sizeof rep.detail,
                      "predicted TCP (%.4g, %.4g, %.4g) m at t = %.3g s leaves the workspace box: %c %s %.4g m",
                      tcp.p[0], tcp.p[1], tcp.p[2], t, "xyz"[i], tcp.p[i] < c.workspace_min[i] ? "<" : ">",
                      tcp.p[i] < c.workspace_min[i] ? c.workspace_min[i] : c.workspace_max[i]);
        finish(false, Reason::OutsideWorkspace);
        return false;
      }
    for (int j = 0; j < 6; ++j) {
      const double lo = arm->limits.position_min[j] + c.joint_margin, hi = arm->limits.position_max[j] - c.joint_margin;
      if (q[j] < lo || q[j] > hi) {
        std::snprintf(rep.detail, sizeof rep.detail,
                      "predicted joint %d (%s) = %.4g rad at t = %.3g s is beyond its limit %.4g rad (margin %.3g)",
                      j, ur::joint_name(j), q[j], t, q[j] < lo ? lo : hi, c.joint_margin);
        finish(false, Reason::JointLimit);
        return false;
      }
    }
    const ur::SingularityMeasures sm = ur::singularity_measures(*arm, q);
    rep.min_wrist = std::min(rep.min_wrist, sm.wrist);
    rep.min_elbow = std::min(rep.min_elbow, sm.elbow);
    rep.min_shoulder = std::min(rep.min_shoulder, sm.shoulder);
    const char* which = sm.wrist < c.min_wrist ? "wrist |sin q5|"
                        : sm.elbow < c.min_elbow ? "elbow |sin q3|"
                        : sm.shoulder < c.min_shoulder ? "shoulder distance [m]" : nullptr;
    if (which) {
      const double v = sm.wrist < c.min_wrist ? sm.wrist : sm.elbow < c.min_elbow ? sm.elbow : sm.shoulder;
      const double lim = sm.wrist < c.min_wrist ? c.min_wrist : sm.elbow < c.min_elbow ? c.min_elbow : c.min_shoulder;
      std::snprintf(rep.detail, sizeof rep.detail, "predicted path at t = %.3g s comes near a singularity: %s = %.4g < %.4g",
                    t, which, v, lim);
      finish(false, Reason::Singularity);
      return false;
    }
    // converged?
    double x[pbd::seds::kMaxDim];
    const int d = ds->dim();
    if (c.space == Space::Cartesian)
      for (int i = 0; i < 3; ++i) x[i] = tcp.p[i];
    else
      for (int i = 0; i < 6; ++i) x[i] = q[i];
    if (distance(*ds, x) <= c.converged_tolerance) {
      rep.time_to_converge = t;
      std::snprintf(rep.detail, sizeof rep.detail, "converges in %.3g s; joint speed ≤ %.3g of the limits", t,
                    rep.max_joint_speed_ratio);
      finish(true, Reason::None);
      return false;
    }
    if (t >= c.check_max_time_s) {
      std::snprintf(rep.detail, sizeof rep.detail,
                    "still %.4g from the target after check_max_time_s %.3g s (tolerance %.3g)", distance(*ds, x), t,
                    c.converged_tolerance);
      finish(false, Reason::NoConvergence);
      return false;
    }
    std::array<double, 6> cmd;
    nominal_command(*ds, c, jmax.data(), x, tcp.R, R_hold, factor, prev, c.check_dt_s, cmd);
    prev = cmd;
    ur::Vec6 qd{};
    if (c.space == Space::Cartesian) {
      rep.max_linear_speed = std::max(rep.max_linear_speed, norm3(cmd.data()));
      const ur::Jacobian J = ur::jacobian(*arm, q, c.tcp_offset);
      qd = ur::solve_dls(J, cmd, c.dls).qd;
    } else {
      qd = cmd;
    }
    double ratio = 0;
    int worst = 0;
    for (int j = 0; j < 6; ++j) {
      const double r = std::fabs(qd[j]) / jmax[j];
      if (r > ratio) {
        ratio = r;
        worst = j;
      }
    }
    rep.max_joint_speed_ratio = std::max(rep.max_joint_speed_ratio, ratio);
    // 1e-9 of slack: a joint-space command limited to the limit by one common factor (limit_each) lands on it only
    // to rounding (|v_i| / (|v_i| / lim_i) can be lim_i + 1 ulp); a real excess (a Cartesian path near a
    // singularity) is far larger.
    if (!(ratio <= 1.0 + 1e-9)) {
      std::snprintf(rep.detail, sizeof rep.detail,
                    "predicted joint %d (%s) speed %.4g rad/s at t = %.3g s exceeds its limit %.4g rad/s", worst,
                    ur::joint_name(worst), std::fabs(qd[worst]), t, jmax[worst]);
      finish(false, Reason::JointSpeed);
      return false;
    }
    for (int j = 0; j < 6; ++j) q[j] += qd[j] * c.check_dt_s;
    ++rep.steps;
    (void)d;
    return true;
  }
};

}  // namespace detail

CheckReport check_rollout(const pbd::seds::DsEvaluator& ds, const ExecutorConfig& config, const RobotInput& state,
                          double speed_factor, const std::array<double, 3>* hold) noexcept {
  const std::array<double, 3> h =
      hold ? *hold : std::array<double, 3>{state.tcp_pose[3], state.tcp_pose[4], state.tcp_pose[5]};
  detail::Rollout r;
  r.init(ds, config, state, speed_factor, h);
  while (r.step()) {
  }
  return r.rep;
}

// ------------------------------------------------------------------------------------------------ DsPolicy

DsPolicy::DsPolicy(ExecutorConfig config) : cfg_(std::move(config)) {
  validate(cfg_);
  arm_ = &ur::arm(cfg_.arm);
  for (int i = 0; i < 6; ++i) joint_speed_max_[i] = arm_->limits.speed_max[i] * cfg_.joint_speed_fraction;
  factor_ = cfg_.speed_factor;
  rollout_ = std::make_unique<detail::Rollout>();
  std::snprintf(detail_, sizeof detail_, "no model yet");
  reason_ = Reason::NoModel;
}

DsPolicy::~DsPolicy() = default;

void DsPolicy::set_model(const pbd::seds::DsModel& model, int64_t stamp_ns) {
  const int want = cfg_.space == Space::Cartesian ? 3 : 6;
  if (model.d != want)
    throw std::invalid_argument("model '" + model.name + "': d = " + std::to_string(model.d) + ": must be " +
                                std::to_string(want) + " for " + to_string(cfg_.space) + " execution");
  if (cfg_.space == Space::Cartesian && !(model.units == "m" || model.units.empty()))
    throw std::invalid_argument("model '" + model.name + "': units = '" + model.units +
                                "': must be 'm' for cartesian execution");
  if (cfg_.space == Space::Cartesian && !(model.frame == "base" || model.frame.empty()))
    throw std::invalid_argument("model '" + model.name + "': frame = '" + model.frame +
                                "': must be 'base' for cartesian execution");
  if (cfg_.space == Space::Joint && !(model.units == "rad" || model.units.empty()))
    throw std::invalid_argument("model '" + model.name + "': units = '" + model.units +
                                "': must be 'rad' for joint execution (a model learned on joint positions)");
  if (cfg_.space == Space::Joint && !(model.frame == "joints" || model.frame.empty()))
    throw std::invalid_argument("model '" + model.name + "': frame = '" + model.frame +
                                "': must be 'joints' for joint execution (a model learned on joint positions)");
  std::unique_ptr<pbd::seds::DsEvaluator> ds;
  try {
    ds = std::make_unique<pbd::seds::DsEvaluator>(model);
  } catch (const pbd::seds::Error& e) {
    throw std::invalid_argument("model '" + model.name + "': " + e.what());
  }
  if (!(pbd::seds::stability_margin(model) < 0))
    throw std::invalid_argument("model '" + model.name + "': stability_margin = " +
                                num(pbd::seds::stability_margin(model)) + ": must be < 0 (not provably stable)");
  const bool moving = state_ == State::Checking || state_ == State::Running || state_ == State::Converged;
  ds_ = std::move(ds);
  model_stamp_ns_ = stamp_ns;
  if (moving) {
    std::snprintf(detail_, sizeof detail_, "a new model arrived while moving: start again to check it");
    enter(State::Stopped, Reason::ModelReplaced, true);
  } else if (reason_ == Reason::NoModel) {
    reason_ = Reason::NotStarted;
    std::snprintf(detail_, sizeof detail_, "model '%s' ready; waiting for start", model.name.c_str());
  }
}

void DsPolicy::enter(State s, Reason r, bool publish_zero) noexcept {
  const bool was_moving = state_ == State::Checking || state_ == State::Running || state_ == State::Converged;
  state_ = s;
  reason_ = r;
  if (publish_zero && was_moving) publish_once_ = true;
  if (s != State::Running && s != State::Converged) {
    v_prev_.fill(0.0);
    cmd_prev_.fill(0.0);
  }
}

bool DsPolicy::start() noexcept {
  if (!ds_) {
    reason_ = Reason::NoModel;
    std::snprintf(detail_, sizeof detail_, "start refused: no model");
    return false;
  }
  if (state_ == State::Checking || state_ == State::Running) return false;
  state_ = State::Checking;
  reason_ = Reason::None;
  check_started_ = false;
  publish_once_ = false;
  std::snprintf(detail_, sizeof detail_, "checking the motion from the current pose");
  return true;
}

bool DsPolicy::stop() noexcept {
  if (state_ == State::Checking || state_ == State::Running || state_ == State::Converged) {
    std::snprintf(detail_, sizeof detail_, "stopped by request");
    enter(State::Stopped, Reason::StoppedByRequest, true);
  }
  return true;
}

bool DsPolicy::set_target(const double* target, int size) noexcept {
  if (!ds_ || !target || size != ds_->dim()) return false;
  for (int i = 0; i < size; ++i)
    if (!std::isfinite(target[i])) return false;
  if (cfg_.space == Space::Cartesian)
    for (int i = 0; i < 3; ++i)
      if (target[i] < cfg_.workspace_min[i] || target[i] > cfg_.workspace_max[i]) return false;
  const Eigen::Map<const Eigen::VectorXd> t(target, size);
  if (!ds_->set_target(t)) return false;
  if (state_ == State::Checking) check_started_ = false;   // the check starts over for the new target
  return true;
}

bool DsPolicy::set_speed_factor(double f) noexcept {
  if (!(f > 0 && f <= cfg_.max_speed_factor)) return false;
  factor_ = f;
  if (state_ == State::Checking) check_started_ = false;   // the check starts over at the new speed
  return true;
}

bool DsPolicy::set_hold_orientation(const std::array<double, 3>& rv) noexcept {
  for (double v : rv)
    if (!std::isfinite(v)) return false;
  hold_rotvec_ = rv;
  hold_given_ = true;
  return true;
}

Command DsPolicy::zero(const StepInput& in) const noexcept {
  Command c;
  c.space = cfg_.space;
  c.acceleration = cfg_.space == Space::Cartesian ? cfg_.max_linear_acceleration : cfg_.max_joint_acceleration;
  c.horizon_s = cfg_.horizon_s;
  c.state = state_;
  c.state_stamp_ns = in.state.stamp_ns;
  c.speed_scale = last_scale_;
  c.distance_to_target = last_distance_;
  return c;
}

void DsPolicy::begin_check(const RobotInput& s) noexcept {
  hold_active_ = hold_given_ ? hold_rotvec_ : std::array<double, 3>{s.tcp_pose[3], s.tcp_pose[4], s.tcp_pose[5]};
  rollout_->init(*ds_, cfg_, s, factor_, hold_active_);
  check_started_ = true;
  if (cfg_.space == Space::Cartesian)
    for (int i = 0; i < 6; ++i) check_start_x_[i] = i < 3 ? s.tcp_pose[i] : 0.0;
  else
    check_start_x_ = s.q;
}

bool DsPolicy::advance_check(int steps) noexcept {
  for (int k = 0; k < steps; ++k)
    if (!rollout_->step()) break;
  if (!rollout_->done) return false;
  check_ = rollout_->rep;
  return true;
}

bool DsPolicy::guard(const RobotInput& s) noexcept {
  for (int i = 0; i < 3; ++i) {
    const double lo = cfg_.workspace_min[i] - cfg_.guard_box_margin, hi = cfg_.workspace_max[i] + cfg_.guard_box_margin;
    if (s.tcp_pose[i] < lo || s.tcp_pose[i] > hi) {
      std::snprintf(detail_, sizeof detail_, "TCP %c = %.4g m is outside the workspace box [%.4g, %.4g] m", "xyz"[i],
                    s.tcp_pose[i], lo, hi);
      enter(State::Stopped, Reason::OutsideWorkspace, true);
      return false;
    }
  }
  const int j = ur::position_limit_violation(*arm_, s.q);
  if (j >= 0) {
    std::snprintf(detail_, sizeof detail_, "joint %d (%s) = %.4g rad is beyond its limit", j, ur::joint_name(j), s.q[j]);
    enter(State::Stopped, Reason::JointLimit, true);
    return false;
  }
  const ur::SingularityMeasures sm = ur::singularity_measures(*arm_, s.q);
  const double f = cfg_.guard_singularity_factor;
  if (sm.wrist < f * cfg_.min_wrist || sm.elbow < f * cfg_.min_elbow || sm.shoulder < f * cfg_.min_shoulder) {
    std::snprintf(detail_, sizeof detail_, "near a singularity: wrist %.3g, elbow %.3g, shoulder %.3g m", sm.wrist,
                  sm.elbow, sm.shoulder);
    enter(State::Stopped, Reason::Singularity, true);
    return false;
  }
  return true;
}

Command DsPolicy::step(const StepInput& in, double dt) noexcept {
  const bool moving = state_ == State::Checking || state_ == State::Running || state_ == State::Converged;
  const double state_age = in.state.stamp_ns ? (in.now_ns - in.state.stamp_ns) * 1e-9 : kInf;
  last_state_age_ = state_age;
  const bool safety_fresh = in.safety.stamp_ns != 0 && (in.now_ns - in.safety.stamp_ns) * 1e-9 <= cfg_.max_safety_age_s;

  if (ds_) {
    double x[pbd::seds::kMaxDim];
    for (int i = 0; i < ds_->dim(); ++i) x[i] = cfg_.space == Space::Cartesian ? in.state.tcp_pose[i] : in.state.q[i];
    last_distance_ = distance(*ds_, x);
  } else {
    last_distance_ = std::numeric_limits<double>::quiet_NaN();
  }

  if (moving) {
    if (!(dt > 0) || !std::isfinite(dt)) {
      std::snprintf(detail_, sizeof detail_, "step dt = %g s: must be > 0", dt);
      enter(State::Stopped, Reason::BadInput, true);
    } else if (!(state_age <= cfg_.max_state_age_s)) {
      std::snprintf(detail_, sizeof detail_, "robot state age %.4g s > max_state_age_s %.4g s", state_age,
                    cfg_.max_state_age_s);
      enter(State::Stopped, Reason::StaleState, true);
    } else if (cfg_.max_model_age_s > 0 &&
               !((in.now_ns - (in.model_stamp_ns ? in.model_stamp_ns : model_stamp_ns_)) * 1e-9 <= cfg_.max_model_age_s)) {
      std::snprintf(detail_, sizeof detail_, "model age > max_model_age_s %.4g s", cfg_.max_model_age_s);
      enter(State::Stopped, Reason::StaleModel, true);
    } else if (cfg_.safety_required && !safety_fresh) {
      std::snprintf(detail_, sizeof detail_, in.safety.stamp_ns ? "safety status age %.4g s > max_safety_age_s %.4g s"
                                                                : "no safety status (max_safety_age_s %.4g s)",
                    in.safety.stamp_ns ? (in.now_ns - in.safety.stamp_ns) * 1e-9 : cfg_.max_safety_age_s,
                    cfg_.max_safety_age_s);
      enter(State::Stopped, Reason::StaleSafety, true);
    } else if (safety_fresh && !in.safety.sensor_ok) {
      std::snprintf(detail_, sizeof detail_, "the safety monitor reports a sensor fault: latched until started again");
      enter(State::Latched, Reason::SafetyFault, true);
    } else if (in.state.protective_stop || latching_safety_mode(in.state.safety_mode)) {
      std::snprintf(detail_, sizeof detail_, "robot safety mode %d%s: latched until started again",
                    static_cast<int>(in.state.safety_mode), in.state.protective_stop ? " (protective stop)" : "");
      enter(State::Latched, Reason::ProtectiveStop, true);
    } else if (in.state.freedrive) {
      std::snprintf(detail_, sizeof detail_, "the arm is in freedrive");
      enter(State::Stopped, Reason::Freedrive, true);
    } else if (!finite6(in.state.tcp_pose) || !finite6(in.state.q)) {
      std::snprintf(detail_, sizeof detail_, "non-finite robot state");
      enter(State::Stopped, Reason::BadInput, true);
    }
  }

  double scale = 1.0;
  if (safety_fresh) scale = std::isfinite(in.safety.speed_scale) ? std::clamp(in.safety.speed_scale, 0.0, 1.0) : 0.0;
  last_scale_ = scale;

  Command c = zero(in);
  switch (state_) {
    case State::Idle:
    case State::Stopped:
    case State::Latched:
      c.publish = publish_once_;
      publish_once_ = false;
      last_speed_ = 0;
      break;
    case State::Checking: {
      c.publish = true;
      if (!check_started_) begin_check(in.state);
      if (advance_check(cfg_.check_steps_per_cycle)) {
        if (!check_.ok) {
          std::snprintf(detail_, sizeof detail_, "check refused: %s: %s", to_string(check_.reason), check_.detail);
          enter(State::Idle, check_.reason, false);
        } else {
          double moved = 0;
          if (cfg_.space == Space::Cartesian) {
            for (int i = 0; i < 3; ++i) moved += std::pow(in.state.tcp_pose[i] - check_start_x_[i], 2);
          } else {
            for (int i = 0; i < 6; ++i) moved += std::pow(in.state.q[i] - check_start_x_[i], 2);
          }
          moved = std::sqrt(moved);
          if (moved > cfg_.check_start_tolerance) {
            std::snprintf(detail_, sizeof detail_, "check refused: the arm moved %.4g during the check > %.4g", moved,
                          cfg_.check_start_tolerance);
            check_.ok = false;
            check_.reason = Reason::MovedDuringCheck;
            enter(State::Idle, Reason::MovedDuringCheck, false);
          } else {
            std::snprintf(detail_, sizeof detail_, "running: %s", check_.detail);
            enter(State::Running, Reason::None, false);
            v_prev_.fill(0.0);
            cmd_prev_.fill(0.0);
            scale_eff_ = 1;
          }
        }
      }
      c.state = state_;
      break;
    }
    case State::Converged:
      c.publish = true;
      last_speed_ = 0;
      ramp_down(c, dt);
      if (cfg_.resume_distance > 0 && last_distance_ > cfg_.resume_distance) {
        enter(State::Running, Reason::None, false);
        std::snprintf(detail_, sizeof detail_, "pushed %.4g from the target: running again", last_distance_);
      } else {
        break;
      }
      [[fallthrough]];
    case State::Running: {
      c.publish = true;
      if (!guard(in.state)) {
        c.state = state_;
        publish_once_ = false;
        last_speed_ = 0;
        break;
      }
      if (last_distance_ <= cfg_.converged_tolerance) {
        enter(State::Converged, Reason::None, false);
        ramp_down(c, dt);
        std::snprintf(detail_, sizeof detail_, "converged: %.4g from the target (tolerance %.4g)", last_distance_,
                      cfg_.converged_tolerance);
        c.state = state_;
        last_speed_ = 0;
        break;
      }
      double x[pbd::seds::kMaxDim];
      for (int i = 0; i < ds_->dim(); ++i) x[i] = cfg_.space == Space::Cartesian ? in.state.tcp_pose[i] : in.state.q[i];
      const ur::Mat3 R = ur::rotvec_to_matrix({in.state.tcp_pose[3], in.state.tcp_pose[4], in.state.tcp_pose[5]});
      const ur::Mat3 R_hold = ur::rotvec_to_matrix(hold_active_);
      std::array<double, 6> v;
      nominal_command(*ds_, cfg_, joint_speed_max_.data(), x, R, R_hold, factor_, v_prev_, dt, v);
      v_prev_ = v;
      // the safety scale: a drop acts at once, a rise is rate-limited
      double vmax = 0;
      if (cfg_.space == Space::Cartesian) {
        vmax = norm3(v.data());
      } else {
        for (int i = 0; i < 6; ++i) vmax = std::max(vmax, std::fabs(v[i]));
      }
      const double a = cfg_.space == Space::Cartesian ? cfg_.max_linear_acceleration : cfg_.max_joint_acceleration;
      const double rise = vmax > 0 ? a * dt / vmax : 1.0;
      scale_eff_ = std::min(scale, scale_eff_ + rise);
      for (double& e : v) e *= scale_eff_;
      cmd_prev_ = v;
      if (cfg_.space == Space::Cartesian) {
        c.twist = v;
        last_speed_ = norm3(v.data());
      } else {
        c.qd = v;
        last_speed_ = norm_n(v.data(), 6);
      }
      c.held_by_safety = scale <= 0;
      c.speed_scale = scale_eff_;
      c.state = state_;
      break;
    }
  }
  if (c.publish) ++commands_;
  return c;
}

void DsPolicy::ramp_down(Command& c, double dt) noexcept {
  // from the last command to zero at the acceleration limit (published while Converged)
  std::array<double, 6> v = cmd_prev_;
  const std::array<double, 6> zero{};
  std::array<double, 6> target = zero;
  if (cfg_.space == Space::Cartesian) {
    limit_step(target.data(), v.data(), 3, cfg_.max_linear_acceleration * dt);
    limit_step(target.data() + 3, v.data() + 3, 3, cfg_.max_angular_acceleration * dt);
    c.twist = target;
  } else {
    limit_each_step(target.data(), v.data(), 6, cfg_.max_joint_acceleration * dt);
    c.qd = target;
  }
  cmd_prev_ = target;
  v_prev_ = target;
  last_speed_ = cfg_.space == Space::Cartesian ? norm3(target.data()) : norm_n(target.data(), 6);
}

Status DsPolicy::status() const noexcept {
  Status s;
  s.state = state_;
  s.reason = reason_;
  s.detail = detail_;
  s.distance_to_target = last_distance_;
  s.commanded_speed = last_speed_;
  s.speed_scale = last_scale_;
  s.speed_factor = factor_;
  s.state_age_s = last_state_age_;
  s.commands = commands_;
  return s;
}

}  // namespace pbd::executor
