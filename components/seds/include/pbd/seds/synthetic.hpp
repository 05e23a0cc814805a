// pbd::seds — seeded generators of synthetic demonstrations, for tests and benchmarks.
//
// Two families:
//  * shapes (S, C, angle, spiral, straight line): a fixed path p(s), s ∈ [0, 1], with p(1) = 0 (the target),
//    followed with a minimum-jerk timing law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (zero speed at both ends).
//    Demonstration n follows p(s) + (1 − s)² δ_n, δ_n a seeded random start offset, so every demo ends
//    exactly at the target and starts from a different point. In 2-D the shape lies in the x–y plane;
//    for d ≥ 3 the extra coordinates decay linearly to 0 (x_i = c_i (1 − s)); for d = 1 the path is 1 − s.
//  * a linear stable system ẋ = A x (A + Aᵀ ≺ 0 is not required, only Hurwitz A), integrated exactly with
//    the matrix exponential, for exactness tests: positions x(t) = e^{At} x0 and velocities A x(t).
//
// The shape has size ~1 (before units_scale). All randomness comes from one std::mt19937_64 seeded with
// `seed`: same options → same bytes.
#pragma once

#include "pbd/seds/types.hpp"

#include <cstdint>
#include <string>

namespace pbd::seds {

/// Which known motion to generate.
enum class SyntheticShape {
  SShape,   ///< S curve: x = −0.5 sin(2πs), y = 1 − s
  CShape,   ///< half circle of radius 0.5 from (0, 1) through (−0.5, 0.5) to the origin
  Angle,    ///< 90° corner: from (−0.6, 1) down to (−0.6, 0), then right to the origin (fillet radius 0.15)
  Spiral,   ///< planar spiral, radius 1 − s, 1.5 turns, ending at the origin
  Line,     ///< straight line from (1, 1, ...) to the origin
  Linear    ///< solution of ẋ = A x (A = SyntheticOptions::A or default_stable_matrix(dim))
};

/// Parses "sshape", "cshape", "angle", "spiral", "line", "linear" (case-insensitive); throws Error otherwise.
SyntheticShape parse_synthetic_shape(const std::string& name);
/// Lower-case name of a shape ("sshape", ...).
std::string to_string(SyntheticShape shape);

/// Options of the generator. Defaults give 4 clean 2-D S-shape demos of 200 samples at 100 Hz, in metres.
struct SyntheticOptions {
  SyntheticShape shape = SyntheticShape::SShape;  ///< motion to generate
  int dim = 2;                     ///< state dimension d, 1..7
  int n_demos = 4;                 ///< number of demonstrations, ≥ 1
  int points = 200;                ///< samples of the motion part of each demo (pauses excluded), ≥ 3
  double rate_hz = 100.0;          ///< nominal sampling rate [Hz], > 0
  double length_jitter = 0.0;      ///< relative random variation of `points` per demo, 0..0.9 (0 = all equal)
  double rate_jitter = 0.0;        ///< relative random variation of the rate per demo, 0..0.9 (0 = all equal)
  double start_spread = 0.1;       ///< std of the start offset δ_n (shapes) [shape units ~1]; for Linear,
                                   ///< starts are random unit-norm directions and this is unused
  double noise_std = 0.0;          ///< std of Gaussian noise added to every position [output units], ≥ 0
  int pause_start = 0;             ///< still samples (copies of the first point) before the motion, ≥ 0
  int pause_end = 0;               ///< still samples (copies of the last point) after the motion, ≥ 0
  double units_scale = 1.0;        ///< multiplies every position and velocity (e.g. 1000 for millimetres), > 0
  std::string units = "m";         ///< unit name recorded in the DemoSet
  Eigen::VectorXd target;          ///< attractor [output units]; empty → origin
  Eigen::MatrixXd A;               ///< d×d Hurwitz matrix for Linear; empty → default_stable_matrix(dim)
  double linear_duration = 5.0;    ///< for Linear only: nominal duration of each demo [s], > 0 (rate_hz unused)
  bool with_velocity = true;       ///< fill Demo::vel with the exact (noise-free) velocity
  std::uint64_t seed = 1;          ///< seed of the std::mt19937_64 used for offsets, jitter and noise
};

/// A d×d matrix with A + Aᵀ ≺ 0 (so ẋ = A x is stable with V = ½‖x‖²) and some rotation:
/// A = −diag(1, 1.5, 2, ...) + ω (skew couplings of neighbouring coordinates), ω = 0.8.
Eigen::MatrixXd default_stable_matrix(int d);

/// Generates the demonstrations. Each Demo has t (starting at 0, uniform step per demo), pos (d×N),
/// vel (exact noise-free velocity, zero in pauses) when with_velocity, and source "synthetic <shape> demo n".
/// For Linear the motion part has `points` samples at step duration/(points − 1) where
/// duration = linear_duration (times the per-demo rate jitter); rate_hz is unused.
/// Throws Error on invalid options (naming the field, value and limit).
DemoSet make_synthetic_demos(const SyntheticOptions& options);

/// Convenience: the linear system ẋ = A x from the given start points (columns of `starts`, d×n),
/// `points` samples each over `duration` seconds, exact positions and velocities, no noise.
DemoSet make_linear_demos(const Eigen::MatrixXd& A, const Eigen::MatrixXd& starts, int points, double duration);

}  // namespace pbd::seds
