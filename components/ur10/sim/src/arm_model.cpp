#include "arm_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace pbd::ursim {
namespace {

constexpr double kEps = 1e-9;
constexpr double kMaxRefPositionError = 0.005;   // [m]   beyond: re-anchor the tool-space reference
constexpr double kMaxRefRotationError = 0.02;    // [rad]
constexpr double kRefCorrectionCycles = 4;       // the reference error is corrected over ~4 periods

double norm3(double x, double y, double z) { return std::sqrt(x * x + y * y + z * z); }

bool all_zero(const Vec6& v) {
  for (double x : v)
    if (x != 0) return false;
  return true;
}

Vec6 scaled(const Vec6& v, double s) {
  Vec6 r;
  for (int i = 0; i < 6; ++i) r[i] = v[i] * s;
  return r;
}

/// Ramps a twist towards `target`: linear part at most `a` per second, angular part at most `a_rot`.
void ramp_twist(Vec6& vel, const Vec6& target, double a, double a_rot, double dt) {
  const double dl = norm3(target[0] - vel[0], target[1] - vel[1], target[2] - vel[2]);
  const double kl = dl > a * dt ? a * dt / dl : 1.0;
  const double da = norm3(target[3] - vel[3], target[4] - vel[4], target[5] - vel[5]);
  const double ka = da > a_rot * dt ? a_rot * dt / da : 1.0;
  for (int i = 0; i < 3; ++i) vel[i] += (target[i] - vel[i]) * kl;
  for (int i = 3; i < 6; ++i) vel[i] += (target[i] - vel[i]) * ka;
  if (kl == 1.0)
    for (int i = 0; i < 3; ++i) vel[i] = target[i];
  if (ka == 1.0)
    for (int i = 3; i < 6; ++i) vel[i] = target[i];
}

/// Ramps joint speeds towards `target`, the joint with the largest change at `a` (all in proportion).
void ramp_joint(Vec6& vel, const Vec6& target, double a, double dt) {
  double m = 0;
  for (int i = 0; i < 6; ++i) m = std::max(m, std::abs(target[i] - vel[i]));
  if (m <= a * dt) {
    vel = target;
    return;
  }
  const double k = a * dt / m;
  for (int i = 0; i < 6; ++i) vel[i] += (target[i] - vel[i]) * k;
}

/// Trapezoid over `length` with speed v and acceleration a; with t > 0 the duration is t (keeping a when
/// it allows, otherwise the acceleration needed). Outputs the peak speed, acceleration and duration.
void trapezoid(double length, double v, double a, double t, double& vpeak, double& acc, double& duration) {
  if (length <= 0) {
    vpeak = acc = duration = 0;
    return;
  }
  if (t > 0) {
    const double disc = a * a * t * t - 4 * a * length;
    if (disc >= 0) {
      v = (a * t - std::sqrt(disc)) / 2;
    } else {
      a = 4 * length / (t * t);
      v = a * t / 2;
    }
  }
  acc = a;
  if (length <= v * v / a) {
    const double ta = std::sqrt(length / a);
    vpeak = a * ta;
    duration = 2 * ta;
  } else {
    vpeak = v;
    duration = length / v + v / a;
  }
}

}  // namespace

ArmModel::ArmModel(const ArmConfig& config, const Vec6& q0) : cfg_(config), arm_(*config.arm), q_(q0) {}

const char* ArmModel::command_name() const {
  switch (active_.mode) {
    case Mode::Idle: return "";
    case Mode::SpeedL: return "speedl";
    case Mode::SpeedJ: return "speedj";
    case Mode::ServoJ: return "servoj";
    case Mode::MoveJ: return "movej";
    case Mode::MoveL: return "movel";
    case Mode::StopL: return "stopl";
    case Mode::StopJ: return "stopj";
    case Mode::Freedrive: return "freedrive";
  }
  return "";
}

bool ArmModel::at_rest() const {
  for (double v : qd_)
    if (std::abs(v) > 1e-9) return false;
  return true;
}

Vec6 ArmModel::dls(const Vec6& twist, const Vec6& tcp) const {
  return ur::solve_dls(ur::jacobian(arm_, q_, tcp), twist).qd;
}

void ArmModel::start(Mode m, double now) {
  const Mode prev = active_.mode;
  const bool keep_ref = (prev == Mode::SpeedL || prev == Mode::StopL) && active_.ref_valid;
  const ur::Transform ref = active_.ref;
  active_ = Active{};
  active_.mode = m;
  active_.id = next_id_++;
  active_.settled = false;
  active_.t0 = now;
  if (keep_ref && (m == Mode::SpeedL || m == Mode::StopL)) {
    active_.ref = ref;
    active_.ref_valid = true;
  }
}

uint64_t ArmModel::command(const MotionCommand& c, double now, const Vec6& tcp, std::string& error) {
  for (double x : c.target) {
    if (!std::isfinite(x)) {
      error = "the target is not finite";
      return 0;
    }
  }
  const Vec6 twist_now = ur::multiply(ur::jacobian(arm_, q_, tcp), qd_);
  switch (c.kind) {
    case MotionCommand::Kind::SpeedL: {
      // Streaming speedl: the ramp goes on from the previous tool-space setpoint, not from the measured twist,
      // which also holds the reference correction of a displaced tool (a push); starting from it fed the
      // correction back into the setpoint every command and the tool ran away from a push.
      const bool from_setpoint = (active_.mode == Mode::SpeedL || active_.mode == Mode::StopL) && active_.ref_valid;
      const Vec6 setpoint = scaled(active_.vel, speed_scaling_);
      start(Mode::SpeedL, now);
      active_.target = c.target;
      active_.a = c.a;
      active_.a_rot = c.a_rot > 0 ? c.a_rot : c.a;
      active_.horizon = c.t;
      active_.vel = from_setpoint ? setpoint : twist_now;
      break;
    }
    case MotionCommand::Kind::SpeedJ:
      start(Mode::SpeedJ, now);
      active_.target = c.target;
      active_.a = c.a;
      active_.horizon = c.t;
      active_.vel = qd_;
      break;
    case MotionCommand::Kind::StopL:
      start(Mode::StopL, now);
      active_.a = c.a;
      active_.a_rot = c.a_rot > 0 ? c.a_rot : c.a;
      active_.vel = twist_now;
      active_.stopping = true;
      break;
    case MotionCommand::Kind::StopJ:
      start(Mode::StopJ, now);
      active_.a = c.a;
      active_.vel = qd_;
      active_.stopping = true;
      break;
    case MotionCommand::Kind::ServoJ: {
      if (ur::position_limit_violation(arm_, c.target) >= 0) {
        error = "the target joint positions are outside the joint limits";
        return 0;
      }
      // Consecutive servoj commands: feed forward the target's rate of change.
      const bool had_previous = active_.mode == Mode::ServoJ && !active_.expired;
      const Vec6 previous = active_.target;
      start(Mode::ServoJ, now);
      active_.target = c.target;
      active_.horizon = c.t;
      active_.lookahead = c.lookahead;
      active_.gain = c.gain;
      active_.servo_ff = Vec6{};
      if (had_previous && c.t > 0)
        for (int i = 0; i < 6; ++i) active_.servo_ff[i] = (c.target[i] - previous[i]) / c.t;
      break;
    }
    case MotionCommand::Kind::MoveJ: {
      Vec6 q1 = c.target;
      if (c.target_is_pose) {
        const ur::IkResult ik = ur::inverse_nearest(arm_, c.target, q_, tcp);
        if (ik.status != ur::IkStatus::Ok) {
          error = ik.status == ur::IkStatus::Unreachable ? "no inverse kinematics solution for the target pose"
                                                         : "the target pose needs joint positions outside the limits";
          return 0;
        }
        q1 = ik.q;
      }
      const int bad = ur::position_limit_violation(arm_, q1);
      if (bad >= 0) {
        error = std::string("the target is outside the limits of joint ") + std::to_string(bad + 1);
        return 0;
      }
      start(Mode::MoveJ, now);
      active_.q0 = q_;
      active_.q1 = q1;
      double D = 0;
      for (int i = 0; i < 6; ++i) D = std::max(D, std::abs(q1[i] - q_[i]));
      double v = c.v, a = c.a;
      for (int i = 0; i < 6; ++i) {
        const double d = std::abs(q1[i] - q_[i]);
        if (d <= 0) continue;
        v = std::min(v, arm_.limits.speed_max[i] * D / d);
        a = std::min(a, arm_.limits.acceleration_max[i] * D / d);
      }
      active_.length = D;
      trapezoid(D, std::min(v, c.v), std::min(a, c.a), c.t, active_.vmax, active_.amax, active_.duration);
      // Limits after the time-based choice.
      if (active_.vmax > v || active_.amax > a) trapezoid(D, std::min(v, active_.vmax), std::min(a, active_.amax), 0, active_.vmax, active_.amax, active_.duration);
      if (D <= 1e-12) {
        active_.settled = true;
        active_.mode = Mode::Idle;
      }
      break;
    }
    case MotionCommand::Kind::MoveL: {
      ur::Transform T1;
      if (c.target_is_pose) {
        T1 = ur::pose_to_transform(c.target);
        const ur::IkResult ik = ur::inverse_nearest(arm_, T1, q_, tcp);
        if (ik.status != ur::IkStatus::Ok) {
          error = ik.status == ur::IkStatus::Unreachable ? "the target pose is not reachable"
                                                         : "the target pose needs joint positions outside the limits";
          return 0;
        }
      } else {
        if (ur::position_limit_violation(arm_, c.target) >= 0) {
          error = "the target joint positions are outside the joint limits";
          return 0;
        }
        T1 = ur::forward_tcp(arm_, c.target, tcp);
      }
      start(Mode::MoveL, now);
      active_.T0 = ur::forward_tcp(arm_, q_, tcp);
      active_.T1 = T1;
      const Vec6 e = ur::pose_error(T1, active_.T0);
      const double L = std::max(norm3(e[0], e[1], e[2]), norm3(e[3], e[4], e[5]));
      active_.length = L;
      trapezoid(L, c.v, c.a, c.t, active_.vmax, active_.amax, active_.duration);
      if (L <= 1e-12) {
        active_.settled = true;
        active_.mode = Mode::Idle;
      }
      break;
    }
  }
  return active_.id;
}

void ArmModel::stop(double decel, double now) {
  start(Mode::StopJ, now);
  active_.a = decel;
  active_.vel = qd_;
  active_.stopping = true;
}

void ArmModel::end_program_motion(double now) {
  if ((active_.mode == Mode::MoveJ || active_.mode == Mode::MoveL) && !active_.settled) stop(10.0, now);
}

void ArmModel::halt() {
  qd_ = Vec6{};
  qdd_ = Vec6{};
  active_.mode = Mode::Idle;
  active_.settled = true;
  commanded_ = setpoint_ = Vec6{};
}

void ArmModel::set_freedrive(bool on) {
  if (on && active_.mode != Mode::Freedrive) {
    start(Mode::Freedrive, active_.t0);
    active_.vel = Vec6{};
  } else if (!on && active_.mode == Mode::Freedrive) {
    start(Mode::StopJ, active_.t0);
    active_.a = 10.0;
    active_.vel = qd_;
  }
}

void ArmModel::push(const Vec3& delta) {
  for (int i = 0; i < 3; ++i) pending_push_[i] += std::isfinite(delta[i]) ? delta[i] : 0.0;
  has_push_ = true;
}

void ArmModel::set_joint_positions(const Vec6& q) {
  q_ = q;
  halt();
}

double ArmModel::profile(double tau) const {
  const double L = active_.length, v = active_.vmax, a = active_.amax, T = active_.duration;
  if (L <= 0 || T <= 0) return L;
  if (tau <= 0) return 0;
  if (tau >= T) return L;
  const double ta = v / a;
  if (tau < ta) return 0.5 * a * tau * tau;
  if (tau > T - ta) return L - 0.5 * a * (T - tau) * (T - tau);
  return 0.5 * a * ta * ta + v * (tau - ta);
}

ArmModel::StepResult ArmModel::step(double now, double dt, double time_scale, const Vec6& tcp) {
  StepResult res;
  const double f = std::clamp(time_scale, 0.0, 1.0);
  // A push displaces the tool as far as the joints can follow in one period.
  if (has_push_) {
    has_push_ = false;
    Vec6 dq = dls({pending_push_[0], pending_push_[1], pending_push_[2], 0, 0, 0}, tcp);
    pending_push_ = {};
    double r = 0;
    for (int i = 0; i < 6; ++i) r = std::max(r, std::abs(dq[i]) / (arm_.limits.speed_max[i] * dt));
    if (r > 1) dq = scaled(dq, 1 / r);
    Vec6 qn = q_;
    for (int i = 0; i < 6; ++i) qn[i] += dq[i];
    if (ur::position_limit_violation(arm_, qn) < 0) q_ = qn;
  }

  Vec6 qd_des{};
  bool cartesian = false;
  Vec6 twist_used{};   // SpeedL/StopL: the reference advances with it
  commanded_ = Vec6{};
  Active& A = active_;
  switch (A.mode) {
    case Mode::Idle: break;
    case Mode::SpeedJ: {
      if (!A.expired && A.horizon > 0 && now >= A.t0 + A.horizon - kEps) {
        A.expired = true;
        A.stopping = true;
      }
      const Vec6 target = A.expired ? Vec6{} : scaled(A.target, f);
      commanded_ = A.expired ? Vec6{} : A.target;
      ramp_joint(A.vel, target, A.a, dt);
      if (A.vel == target) A.settled = true;
      qd_des = A.vel;
      break;
    }
    case Mode::StopJ: {
      ramp_joint(A.vel, Vec6{}, A.a, dt);
      qd_des = A.vel;
      break;
    }
    case Mode::SpeedL:
    case Mode::StopL: {
      if (A.mode == Mode::SpeedL && !A.expired && A.horizon > 0 && now >= A.t0 + A.horizon - kEps) {
        A.expired = true;
        A.stopping = true;
      }
      const bool moving_cmd = A.mode == Mode::SpeedL && !A.expired;
      const Vec6 target = moving_cmd ? scaled(A.target, f) : Vec6{};
      commanded_ = moving_cmd ? A.target : Vec6{};
      ramp_twist(A.vel, target, A.a, A.a_rot, dt);
      if (A.mode == Mode::SpeedL && A.vel == target) A.settled = true;
      const ur::Transform Tact = ur::forward_tcp(arm_, q_, tcp);
      if (!A.ref_valid) {
        A.ref = Tact;
        A.ref_valid = true;
      }
      Vec6 err = ur::pose_error(A.ref, Tact);
      if (norm3(err[0], err[1], err[2]) > kMaxRefPositionError || norm3(err[3], err[4], err[5]) > kMaxRefRotationError) {
        A.ref = Tact;
        err = Vec6{};
      }
      // Track the reference while moving; once the ramp is at zero while stopping, just come to rest.
      Vec6 v = A.vel;
      if (moving_cmd || !all_zero(A.vel))
        for (int i = 0; i < 6; ++i) v[i] += err[i] / (kRefCorrectionCycles * dt);
      twist_used = A.vel;
      qd_des = dls(v, tcp);
      cartesian = !all_zero(A.vel);
      break;
    }
    case Mode::ServoJ: {
      if (!A.expired && now >= A.t0 + A.horizon - kEps) {
        A.expired = true;
        A.servo_ff = Vec6{};
      }
      const double k = std::min(A.gain / 300.0 / A.lookahead, 0.5 / dt);
      for (int i = 0; i < 6; ++i) qd_des[i] = f * (A.servo_ff[i] + k * (A.target[i] - q_[i]));
      commanded_ = qd_des;
      break;
    }
    case Mode::MoveJ: {
      const double tau_next = A.tau + f * dt;
      const double s = A.length > 0 ? profile(tau_next) / A.length : 1.0;
      for (int i = 0; i < 6; ++i) {
        const double qref = A.q0[i] + (A.q1[i] - A.q0[i]) * s;
        qd_des[i] = (qref - q_[i]) / dt;
      }
      commanded_ = qd_des;
      break;
    }
    case Mode::MoveL: {
      const double tau_next = A.tau + f * dt;
      const double s = A.length > 0 ? profile(tau_next) / A.length : 1.0;
      const Vec6 p0 = ur::transform_to_pose(A.T0), p1 = ur::transform_to_pose(A.T1);
      const ur::Transform Tref = ur::pose_to_transform(ur::interpolate_pose(p0, p1, s));
      const ur::Transform Tact = ur::forward_tcp(arm_, q_, tcp);
      Vec6 v = ur::pose_error(Tref, Tact);
      for (auto& x : v) x /= dt;
      commanded_ = v;
      qd_des = dls(v, tcp);
      cartesian = true;
      break;
    }
    case Mode::Freedrive: {
      const Vec6 target = hand_.holding ? hand_.pull : Vec6{};
      const double k = std::min(1.0, dt / std::max(cfg_.freedrive_time_constant, 1e-6));
      for (int i = 0; i < 6; ++i) A.vel[i] += (std::isfinite(target[i]) ? target[i] - A.vel[i] : -A.vel[i]) * k;
      if (!hand_.holding) {
        double m = 0;
        for (double x : A.vel) m = std::max(m, std::abs(x));
        if (m < 1e-5) A.vel = Vec6{};
      }
      commanded_ = target;
      qd_des = dls(A.vel, tcp);
      break;
    }
  }
  setpoint_ = A.mode == Mode::SpeedL || A.mode == Mode::StopL || A.mode == Mode::Freedrive ? A.vel : qd_des;

  // Joint speed limit (uniform scaling keeps the direction) and acceleration limit.
  for (double& x : qd_des)
    if (!std::isfinite(x)) x = 0;
  const double ratio = ur::speed_limit_ratio(arm_, qd_des);
  speed_scaling_ = ratio > 1 ? 1 / ratio : 1.0;
  Vec6 qd_new = scaled(qd_des, speed_scaling_);
  double ar = 0;
  for (int i = 0; i < 6; ++i) ar = std::max(ar, std::abs(qd_new[i] - qd_[i]) / (arm_.limits.acceleration_max[i] * dt));
  if (ar > 1)
    for (int i = 0; i < 6; ++i) qd_new[i] = qd_[i] + (qd_new[i] - qd_[i]) / ar;

  Vec6 q_new = q_;
  for (int i = 0; i < 6; ++i) q_new[i] += qd_new[i] * dt;

  // Protective stop: a joint passing its limit (moving outwards).
  for (int i = 0; i < 6; ++i) {
    const bool out_hi = q_new[i] > arm_.limits.position_max[i] && q_new[i] > q_[i];
    const bool out_lo = q_new[i] < arm_.limits.position_min[i] && q_new[i] < q_[i];
    if (out_hi || out_lo) {
      res.protective_stop = true;
      res.reason = "joint " + std::to_string(i + 1) + " limit";
      halt();
      return res;
    }
  }
  // Protective stop: approaching a singularity during tool-space motion.
  if (cartesian) {
    const ur::SingularityMeasures m0 = ur::singularity_measures(arm_, q_);
    const ur::SingularityMeasures m1 = ur::singularity_measures(arm_, q_new);
    const char* kind = nullptr;
    double value = 0;
    if (m1.wrist < cfg_.wrist_threshold && m1.wrist < m0.wrist - 1e-12) { kind = "wrist"; value = m1.wrist; }
    else if (m1.elbow < cfg_.elbow_threshold && m1.elbow < m0.elbow - 1e-12) { kind = "elbow"; value = m1.elbow; }
    else if (m1.shoulder < cfg_.shoulder_threshold && m1.shoulder < m0.shoulder - 1e-12) { kind = "shoulder"; value = m1.shoulder; }
    if (kind != nullptr) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "singularity: %s (measure %.3g, manipulability %.2e)", kind, value, m1.manipulability);
      res.protective_stop = true;
      res.reason = buf;
      halt();
      return res;
    }
  }

  for (int i = 0; i < 6; ++i) qdd_[i] = (qd_new[i] - qd_[i]) / dt;
  q_ = q_new;
  qd_ = qd_new;

  // Bookkeeping after the motion.
  switch (A.mode) {
    case Mode::SpeedL:
    case Mode::StopL:
      A.ref = ur::integrate_twist(A.ref, scaled(twist_used, speed_scaling_), dt);
      if ((A.mode == Mode::StopL || A.expired) && all_zero(A.vel) && all_zero(qd_)) A.settled = true;
      break;
    case Mode::StopJ:
      if (all_zero(A.vel) && all_zero(qd_)) A.settled = true;
      break;
    case Mode::MoveJ:
    case Mode::MoveL: {
      // The trajectory advances with the speed scaling so that it does not run away from the arm.
      A.tau += f * dt * speed_scaling_;
      if (A.tau >= A.duration) {
        double e = 0;
        if (A.mode == Mode::MoveJ) {
          for (int i = 0; i < 6; ++i) e = std::max(e, std::abs(A.q1[i] - q_[i]));
        } else {
          const Vec6 pe = ur::pose_error(A.T1, ur::forward_tcp(arm_, q_, tcp));
          for (double x : pe) e = std::max(e, std::abs(x));
        }
        double v = 0;
        for (double x : qd_) v = std::max(v, std::abs(x));
        if ((e < 1e-7 && v < 1e-3) || A.tau > A.duration + 2.0) A.settled = true;
      }
      break;
    }
    default: break;
  }
  // A stop (or an expired speed command) that has come to rest ends the motion.
  if (A.stopping && A.settled && all_zero(qd_) && (A.mode == Mode::StopJ || A.mode == Mode::StopL || A.expired)) {
    res.came_to_rest = true;
    A.mode = Mode::Idle;
    A.stopping = false;
  } else if ((A.mode == Mode::MoveJ || A.mode == Mode::MoveL) && A.settled) {
    A.mode = Mode::Idle;
  }
  return res;
}

}  // namespace pbd::ursim
