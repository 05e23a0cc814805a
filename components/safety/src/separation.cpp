#include "pbd/safety/separation.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pbd::safety {

namespace {

[[noreturn]] void bad(const char* field, double value, const char* limit) {
  std::ostringstream s;
  s << field << " = " << value << " is invalid: " << limit;
  throw std::invalid_argument(s.str());
}

void require_finite_at_least(const char* field, double v, double lo, const char* limit) {
  if (!std::isfinite(v) || v < lo) bad(field, v, limit);
}

void require_positive(const char* field, double v) {
  if (!std::isfinite(v) || !(v > 0)) bad(field, v, "must be finite and > 0");
}

}  // namespace

Separation::Separation(const SeparationParams& p) : p_(p) {
  require_finite_at_least("separation.reaction_time", p.reaction_time, 0, "must be finite and >= 0 s");
  require_positive("separation.deceleration", p.deceleration);
  require_finite_at_least("separation.stop_delay", p.stop_delay, 0, "must be finite and >= 0 s");
  require_positive("separation.robot_max_speed", p.robot_max_speed);
  require_positive("separation.person_speed", p.person_speed);
  if (!std::isfinite(p.person_speed_reach) || p.person_speed_reach < p.person_speed)
    bad("separation.person_speed_reach", p.person_speed_reach, "must be finite and >= separation.person_speed");
  require_finite_at_least("separation.reach_distance", p.reach_distance, 0, "must be finite and >= 0 m");
  require_finite_at_least("separation.intrusion_distance", p.intrusion_distance, 0, "must be finite and >= 0 m");
  require_finite_at_least("separation.robot_uncertainty", p.robot_uncertainty, 0, "must be finite and >= 0 m");
  if (p.stopping == StoppingModel::ConstantTime) {
    const double needed = p.stop_delay + p.robot_max_speed / p.deceleration;
    if (!std::isfinite(p.stopping_time) || p.stopping_time < needed) {
      std::ostringstream s;
      s << "separation.stopping_time = " << p.stopping_time << " s is below stop_delay + robot_max_speed / deceleration = "
        << needed << " s (the robot cannot stop that fast)";
      throw std::invalid_argument(s.str());
    }
  }
}

double Separation::person_speed(double separation) const noexcept {
  return separation <= p_.reach_distance ? p_.person_speed_reach : p_.person_speed;
}

double Separation::stopping_time(double v) const noexcept {
  if (p_.stopping == StoppingModel::ConstantTime) return p_.stopping_time;
  return p_.stop_delay + std::max(0.0, v) / p_.deceleration;
}

double Separation::stopping_distance(double v) const noexcept {
  v = std::max(0.0, v);
  if (p_.stopping == StoppingModel::ConstantTime) return v * p_.stopping_time / 2;
  return v * p_.stop_delay + v * v / (2 * p_.deceleration);
}

double Separation::protective_distance(double v_r, double z_d, double separation) const noexcept {
  v_r = std::max(0.0, v_r);
  const double v_h = person_speed(separation);
  return v_h * (p_.reaction_time + stopping_time(v_r)) + v_r * p_.reaction_time + stopping_distance(v_r) +
         p_.intrusion_distance + z_d + p_.robot_uncertainty;
}

double Separation::max_speed(double d, double z_d) const noexcept {
  if (std::isnan(d)) return 0;
  if (std::isinf(d)) return d > 0 ? p_.robot_max_speed : 0;
  const double v_h = person_speed(d);
  const double fixed = p_.intrusion_distance + z_d + p_.robot_uncertainty;
  double v = 0;
  if (p_.stopping == StoppingModel::ConstantTime) {
    const double T = p_.reaction_time + p_.stopping_time;
    v = (d - v_h * T - fixed) / (p_.reaction_time + p_.stopping_time / 2);
  } else {
    // S_p(v) = v^2/(2a) + v (T_r + t0 + v_h/a) + v_h (T_r + t0) + fixed = d
    const double A = 1.0 / (2 * p_.deceleration);
    const double B = p_.reaction_time + p_.stop_delay + v_h / p_.deceleration;
    const double K = v_h * (p_.reaction_time + p_.stop_delay) + fixed - d;
    if (K >= 0) return 0;
    v = 2 * (-K) / (B + std::sqrt(B * B - 4 * A * K));   // the positive root, cancellation-free
  }
  if (!(v > 0)) return 0;
  return std::min(v, p_.robot_max_speed);
}

double sensor_uncertainty(const SensorParams& s, double z, double lateral) noexcept {
  return s.noise_sigmas * depth_noise_sigma(z) + 0.5 * depth_resolution(z, s.unit) + s.calibration_residual + lateral;
}

void validate(const SensorParams& s) {
  if (!std::isfinite(s.calibration_residual) || !(s.calibration_residual > 0)) {
    std::ostringstream m;
    m << "sensor.calibration_residual = " << s.calibration_residual
      << " m is invalid: must be the camera calibration's residual, finite and > 0 (it is never assumed 0)";
    throw std::invalid_argument(m.str());
  }
  if (!std::isfinite(s.noise_sigmas) || !(s.noise_sigmas > 0)) bad("sensor.noise_sigmas", s.noise_sigmas, "must be finite and > 0");
}

}  // namespace pbd::safety
