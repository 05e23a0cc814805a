// pbd::seds — the learning core's shared data types. No DDS dependency.
//
// Conventions (every module of the learning core keeps them):
//  * a state is a column vector of dimension d (1..7): Cartesian position [m or the data's own unit]
//    or joint angles [rad];
//  * a set of points is a d×N matrix (one column per sample);
//  * time is in seconds;
//  * a model is trained in *normalised* coordinates x̃ = (x − target) / scale, so the optimizer sees
//    numbers of order 1 whatever the unit; a DsModel stores target and scale and maps back itself.
#pragma once

#include <Eigen/Dense>

#include <stdexcept>
#include <string>
#include <vector>

namespace pbd::seds {

/// The one error type of the learning core. The message names the offending input:
/// file, demo index (0-based), row (1-based, as an editor shows it), key or parameter, value and limit.
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// One demonstration as recorded: time stamps and positions, nothing derived.
/// Filled by the file readers (CSV, LASA .mat) and by the demo recorder (from robot/state samples).
struct Demo {
  std::vector<double> t;   ///< time stamps [s], strictly increasing; any rate, need not be uniform
  Eigen::MatrixXd pos;     ///< d×N positions, column j at time t[j]
  Eigen::MatrixXd vel;     ///< d×N velocities if the source had them (LASA `vel`), else empty (0×0)
  std::string source;      ///< where it came from, for error messages: "file.csv demo 3", "robot ur10 take 2"
};

/// A set of demonstrations of one motion, all of the same dimension.
struct DemoSet {
  std::string name;                 ///< motion name, e.g. "Angle", "G_angle"
  std::string units = "m";          ///< length unit of the positions: "m", "mm", "cm", "px", "rad"
  std::string frame = "base";       ///< frame the positions are expressed in
  std::vector<Demo> demos;
  int dim() const { return demos.empty() ? 0 : static_cast<int>(demos.front().pos.rows()); }
};

/// Training data after preprocessing, in normalised coordinates (target at the origin, unit scale).
struct TrainingSet {
  Eigen::MatrixXd x;               ///< d×T positions x̃ (normalised)
  Eigen::MatrixXd xd;              ///< d×T velocities dx̃/dt (normalised units per second)
  std::vector<int> lengths;        ///< samples per demonstration; they add up to T
  std::vector<std::vector<double>> t;  ///< per demo, the time stamps of its samples [s]
  Eigen::VectorXd target;          ///< the attractor in original coordinates (d)
  double scale = 1.0;              ///< original unit per normalised unit: x = target + scale · x̃
  std::string units = "m";         ///< original length unit
  std::string frame = "base";      ///< original frame
  std::string preprocessing;       ///< one-line human-readable record of what was done
  int dim() const { return static_cast<int>(x.rows()); }
  int size() const { return static_cast<int>(x.cols()); }
};

/// A Gaussian mixture over D-dimensional points: K components.
struct Gmm {
  Eigen::VectorXd priors;                 ///< K mixing weights, positive, summing to 1
  Eigen::MatrixXd means;                  ///< D×K means, column k is μ_k
  std::vector<Eigen::MatrixXd> covs;      ///< K covariances, D×D, symmetric positive definite
  int dim() const { return static_cast<int>(means.rows()); }
  int k() const { return static_cast<int>(means.cols()); }
};

/// Which cost a SEDS model was fitted with.
enum class Objective { Likelihood, Mse };

/// How stability was imposed.
enum class StabilityMode {
  Constraint,      ///< SEDS: A_k + A_kᵀ ≺ 0 as nonlinear inequality constraints (report eqs. 9–10)
  Parametrised,    ///< stable by construction: A_k = −(M Mᵀ + εI) + (S − Sᵀ); unconstrained
  Lyapunov         ///< learned V = x̃ᵀ P x̃, P ≻ 0, constraints A_kᵀ P + P A_k ≺ 0
};

/// How the DS evaluator shapes the learned field f into the executed one, ẋ = σ(x) · (b(x) · f(x) − c(x) · e), with
/// two positive scalar factors and an approach term, e = x − target (V = eᵀP e still decreases along every trajectory,
/// faster than with f: the stability proof is unchanged; where c = 0 the paths are those of f, only travelled at
/// another speed). Original units; 0 switches a part off.
///  * b ≥ 1, the speed floor (minimum rate): wherever the learned field is slower than
///    v_min(r) = ρ · rR/√(r² + R²), r = ‖e‖_P, it is sped up to it — a rate ρ near the target (r ≪ R), a speed ρR
///    far from it. Where the demonstrations paused or turned back (zero velocity away from the target, which a
///    first-order DS turns into a stall) the motion goes on, and it does not crawl at the end: along a path that
///    heads for the target (cos∠(ẋ, −e) ≥ c) it arrives within ε in t ≤ ((r₀ − ε)/(ρR) + ln(r₀/ε)/ρ)/c. The bench
///    checks arrival on every demonstration (metrics.hpp: reach). A smooth max (C¹) joins 1 and v_min/‖f‖.
///  * the approach term −c(x)·e, c ≥ 0 (not a scalar factor, but it only makes V fall faster): wherever b·f
///    approaches the target slower than at rate ρ_a in the P-norm (−ṙ < ρ_a r, e.g. a flow that circles the
///    target), −c e is added with the smallest c (smoothly) that restores −ṙ ≥ ρ_a r. So, where the speed limit does
///    not cut in, r(t) ≤ r₀ e^{−ρ_a t}: every motion arrives within ε in t ≤ ln(r₀/ε)/ρ_a, from anywhere. Elsewhere
///    the field is b·f unchanged.
///  * σ ≤ 1, the speed limit: ‖ẋ‖ is left alone up to speed_onset and saturates smoothly (C²) towards max_speed:
///    ‖ẋ‖ ↦ v₀ + (v_max − v₀)·tanh((‖ẋ‖ − v₀)/(v_max − v₀)) above v₀. So ‖ẋ‖ ≤ max_speed everywhere (equality
///    only in the limit, or in rounding far away). Applied after the floor: the limit wins.
struct VelocityShaping {
  double min_rate = 0.0;     ///< ρ [1/s]; 0 = no speed floor
  double rate_radius = 0.0;  ///< R [length unit]; > 0 when min_rate > 0
  double max_speed = 0.0;    ///< v_max [length unit/s]; 0 = no speed limit
  double speed_onset = 0.0;  ///< v₀ [length unit/s]; 0 < v₀ < v_max when max_speed > 0
  double approach_rate = 0.0;  ///< ρ_a [1/s]; 0 = no approach term
  bool operator==(const VelocityShaping& o) const {
    return min_rate == o.min_rate && rate_radius == o.rate_radius && max_speed == o.max_speed &&
           speed_onset == o.speed_onset && approach_rate == o.approach_rate;
  }
  bool operator!=(const VelocityShaping& o) const { return !(*this == o); }
};

/// A learned dynamical system ẋ = f(x) = scale · Σ_k h_k(x̃) A_k x̃ with x̃ = (x − target)/scale
/// (b_k = −A_k ξ* is implied by training with the target at the origin).
/// The gating h_k uses the position marginal of the GMM: priors, mu (d×K), sigma (K of d×d).
struct DsModel {
  std::string name;                       ///< motion / model name
  int d = 0;                              ///< state dimension
  Eigen::VectorXd priors;                 ///< K
  Eigen::MatrixXd mu;                     ///< d×K position means (normalised)
  std::vector<Eigen::MatrixXd> sigma;     ///< K position covariances (normalised)
  std::vector<Eigen::MatrixXd> A;         ///< K system matrices (normalised positions → normalised velocities)
  Eigen::MatrixXd P;                      ///< d×d Lyapunov matrix (identity unless StabilityMode::Lyapunov)
  Eigen::VectorXd target;                 ///< attractor, original units (can be moved at run time)
  double scale = 1.0;                     ///< original unit per normalised unit
  std::string units = "m";
  std::string frame = "base";
  Objective objective = Objective::Likelihood;
  StabilityMode stability = StabilityMode::Constraint;
  std::string solver;                     ///< e.g. "ipopt", "nlopt:slsqp"
  double stability_margin = 0.0;          ///< max_k λ_max(A_k + A_kᵀ) (or of A_kᵀP + P A_k); < 0 when stable
  VelocityShaping shaping;                ///< minimum rate and speed limit applied by the evaluator (off by default)
  int k() const { return static_cast<int>(mu.cols()); }
};

}  // namespace pbd::seds
