// pbd::safety — the speed-and-separation formula of ISO/TS 15066 clause 5.5.4 (now ISO 10218-2:2025).
//
// S_p(v_r) = S_h + S_r + S_s + C + Z_d + Z_r with
//   S_h = v_h (T_r + T_s)   the person's travel while the robot reacts and stops,
//   S_r = v_r T_r           the robot's travel during the reaction time,
//   S_s                     the robot's stopping distance,
//   C   intrusion distance, Z_d sensor uncertainty, Z_r robot position uncertainty.
// v_h follows ISO 13855: 2.0 m/s when the separation is at most `reach_distance` (reaching close to the
// arm), 1.6 m/s (walking) beyond.
//
// Two stopping models, both tied to the deceleration limit `deceleration` (the smaller of the executor's
// deceleration limit and the speedl acceleration) so that T_s is never shorter than what the robot can do:
//  - Deceleration (default): T_s(v) = stop_delay + v / a, S_s(v) = v stop_delay + v^2 / (2 a);
//    v_max(d) is the positive root of the resulting quadratic S_p(v) = d.
//  - ConstantTime: the facts page's form, T_s fixed, S_s = v T_s / 2, so
//    v_max(d) = (d - v_h (T_r + T_s) - C - Z_d - Z_r) / (T_r + T_s / 2); T_s must be at least
//    stop_delay + robot_max_speed / a (checked at construction).
// v_max is clamped to [0, robot_max_speed].
//
// This is an additional layer that follows the standard's formula; it is NOT a conforming ISO/TS 15066 /
// ISO 10218-2:2025 safety function (a Kinect over DDS is not a safety-rated sensor).
#pragma once

#include "pbd/safety/depth.hpp"

#include <limits>

namespace pbd::safety {

enum class StoppingModel { Deceleration, ConstantTime };

struct SeparationParams {
  double reaction_time = 0.15;          ///< T_r: sensing + processing + command + controller [s]
  StoppingModel stopping = StoppingModel::Deceleration;
  double deceleration = 1.0;            ///< a: deceleration limit of the robot's motion [m/s^2] (> 0)
  double stop_delay = 0.0;              ///< controller latency before braking starts [s]
  double stopping_time = 0.5;           ///< T_s for StoppingModel::ConstantTime [s]
  double robot_max_speed = 0.5;         ///< the robot's largest speed at speed scale 1 [m/s]
  double person_speed = 1.6;            ///< v_h walking (ISO 13855) [m/s]
  double person_speed_reach = 2.0;      ///< v_h reaching close to the arm (ISO 13855) [m/s]
  double reach_distance = 0.5;          ///< separation at or below which person_speed_reach applies [m]
  double intrusion_distance = 0.2;      ///< C [m]
  double robot_uncertainty = 0.01;      ///< Z_r [m]
};

/// Z_d = noise_sigmas * 1.4e-3 z^2 + resolution(z) / 2 + calibration_residual + lateral (a per-point
/// footprint margin the caller adds, e.g. a cell's half diagonal). calibration_residual has no default:
/// it must come from the calibration (pbd calibrate camera) and be > 0.
struct SensorParams {
  double noise_sigmas = 3.0;                                            ///< [-] (> 0)
  double calibration_residual = std::numeric_limits<double>::quiet_NaN();   ///< [m], required, > 0
  DepthUnit unit = DepthUnit::RawDisparity;
};

/// Checks parameters at construction (std::invalid_argument naming field, value and limit); then every
/// member function is noexcept and allocation-free.
class Separation {
 public:
  explicit Separation(const SeparationParams& params);
  const SeparationParams& params() const noexcept { return p_; }

  /// v_h for a separation d [m/s].
  double person_speed(double separation) const noexcept;
  /// T_s for a robot moving at v [s].
  double stopping_time(double v) const noexcept;
  /// S_s for a robot moving at v [m].
  double stopping_distance(double v) const noexcept;
  /// S_p for robot speed v_r toward the person, sensor uncertainty z_d, at separation d (for v_h) [m].
  double protective_distance(double v_r, double z_d, double separation) const noexcept;
  /// The largest v in [0, robot_max_speed] with S_p(v) <= d [m/s]; 0 when even S_p(0) > d.
  double max_speed(double separation, double z_d) const noexcept;

 private:
  SeparationParams p_;
};

/// Z_d at depth z [m] (see SensorParams) plus `lateral` [m].
double sensor_uncertainty(const SensorParams& sensor, double z, double lateral = 0) noexcept;
/// Throws std::invalid_argument when calibration_residual is unset / <= 0 or noise_sigmas <= 0.
void validate(const SensorParams& sensor);

}  // namespace pbd::safety
