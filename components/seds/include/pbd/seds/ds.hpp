// pbd::seds — evaluating a learned dynamical system ẋ = f(x) and reproducing motions with it.
//
// The learned field (normalised coordinates x̃ = (x − target)/scale, what SEDS fits):
//   f̃(x̃) = Σ_k h_k(x̃) A_k x̃,   h_k(x̃) = π_k N(x̃; μ_k, Σ_k) / Σ_i π_i N(x̃; μ_i, Σ_i)   (log-sum-exp: safe far away),
// in original units f(x) = scale · f̃(x̃). The executed field (types.hpp: VelocityShaping, stored in the model file) is
//   ẋ = σ(x) · (b(x) · f(x) − c(x) · e),   e = x − target,
// b ≥ 1 the speed floor (minimum rate: no stall, no crawl at the end), c ≥ 0 the optional approach term (a minimum
// rate of approach, bounded arrival time from anywhere), σ ≤ 1 the speed limit (‖ẋ‖ ≤ max_speed everywhere). The
// factors are positive scalars and −c·e only pulls towards the target, so the model's Lyapunov function V = eᵀP e
// still decreases along every trajectory (the stability proof holds unchanged). DsEvaluator::velocity,
// velocity_jacobian, velocities and reproduce() use the executed field; velocity_normalised gives the learned f̃
// (what the optimiser fitted). set_shaping changes the shaping at run time (e.g. a task's lower speed limit).
//
// This is the one evaluator of the project: benchmarks, `pbd eval`, plots and the robot executor use it.
// DsEvaluator precomputes Σ_k⁻¹ and log-normalisers once; its per-call methods allocate nothing (fixed-capacity
// stack vectors, d ≤ 7), never throw, and are safe to call concurrently from several threads (const). A call
// costs a few hundred ns for d = 2..3, K = 6 (docs/benchmarks.md).
#pragma once

#include "pbd/seds/types.hpp"

#include <limits>
#include <string>
#include <vector>

namespace pbd::seds {

/// Largest state dimension supported by the evaluator.
inline constexpr int kMaxDim = 7;

/// Checks a DsModel's structure: 1 ≤ d ≤ 7, K ≥ 1, sizes consistent, priors > 0, Σ_k ≻ 0, scale > 0, target
/// of size d, P empty or d×d symmetric positive definite, the shaping valid (check_shaping), everything finite.
/// Throws Error naming the field and component. (Stability is checked separately: stability_margin; model files
/// refuse unstable models.)
void validate(const DsModel& model);

/// Checks a shaping: every field finite and ≥ 0; min_rate > 0 needs rate_radius > 0; max_speed > 0 needs
/// 0 < speed_onset < max_speed. Returns "" when valid, else what is wrong (field, value, limit).
std::string check_shaping(const VelocityShaping& shaping);

/// True when the model's Lyapunov function is V = x̃ᵀP x̃ with a P other than the identity.
bool uses_lyapunov_matrix(const DsModel& model);

/// max_k λ_max(A_k + A_kᵀ), or max_k λ_max(A_kᵀP + P A_k) when uses_lyapunov_matrix(); < 0 ⇔ provably
/// globally asymptotically stable (V decreases along every trajectory). `worst_component` (if given) receives
/// the k attaining the maximum. +inf if an A_k is not finite.
double stability_margin(const DsModel& model, int* worst_component = nullptr);

/// The formula stability_margin() evaluates for this model, for printing: "max_k λmax(A_k + A_kᵀ)" or
/// "max_k λmax(A_kᵀP + P A_k)".
const char* stability_margin_formula(const DsModel& model);

/// Fast evaluator of a DsModel (copies what it needs; the model may go away).
class DsEvaluator {
public:
  /// Validates the model (throws Error) and precomputes inverse covariances and log-determinants.
  explicit DsEvaluator(const DsModel& model);

  int dim() const { return d_; }                 ///< state dimension d
  int k() const { return K_; }                   ///< number of components
  double scale() const { return scale_; }        ///< original unit per normalised unit
  const Eigen::VectorXd& target() const { return target_; }  ///< current attractor [original units]

  /// Moves the attractor (original units). Not concurrent with evaluations; allocates nothing if size d.
  /// Returns false (and changes nothing) if the size is wrong or a value is not finite.
  bool set_target(const Eigen::Ref<const Eigen::VectorXd>& target);
  /// The shaping in use (the model's unless set_shaping changed it).
  const VelocityShaping& shaping() const { return shaping_; }
  /// Replaces the shaping (e.g. a lower speed limit for a task; all zeros = the learned field as is). Not concurrent
  /// with evaluations; allocates nothing. Returns false (and changes nothing) if invalid (check_shaping).
  bool set_shaping(const VelocityShaping& shaping);

  /// ẋ in original units (the executed field: learned f with the shaping); x and xd of size d (xd may not alias x).
  void velocity(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> xd) const;
  /// Same on raw arrays of d doubles.
  void velocity(const double* x, double* xd) const;
  /// ẋ and its Jacobian J = ∂ẋ/∂x (d×d, column-major, 1/s: the same in both unit systems), shaping included.
  void velocity_jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> xd,
                         Eigen::Ref<Eigen::MatrixXd> J) const;
  /// The learned field in normalised coordinates, f̃(x̃) = Σ h_k(x̃) A_k x̃ (what SEDS fits to TrainingSet::xd),
  /// without the shaping.
  void velocity_normalised(const Eigen::Ref<const Eigen::VectorXd>& xn, Eigen::Ref<Eigen::VectorXd> xdn) const;
  /// Gating weights h_k(x̃) for an original-unit x (h of size K; sums to 1).
  void gating(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> h) const;

  /// Convenience (allocating) forms.
  Eigen::VectorXd operator()(const Eigen::VectorXd& x) const;
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& x) const;
  /// f at every column of X (d×N, original units).
  Eigen::MatrixXd velocities(const Eigen::MatrixXd& X) const;

private:
  template <bool WithJacobian>
  void eval(const double* xn, double* out, double* J) const;
  template <bool WithJacobian>
  void shaped(const double* x, double* out, double* J) const;

  int d_ = 0, K_ = 0;
  double scale_ = 1.0;
  Eigen::VectorXd target_;
  Eigen::MatrixXd P_;                    // Lyapunov matrix (identity when the model has none)
  bool with_p_ = false;
  VelocityShaping shaping_;
  Eigen::VectorXd logc_;                 // log π_k − ½ log det Σ_k − (d/2) log 2π
  Eigen::MatrixXd mu_;                   // d×K
  std::vector<Eigen::MatrixXd> inv_;     // Σ_k⁻¹
  std::vector<Eigen::MatrixXd> A_;
};

/// Time integration scheme.
enum class Integrator { Euler, Rk4 };

/// Options of `reproduce`.
struct ReproduceOptions {
  double dt = 0.01;                      ///< time step [s], > 0
  double max_time = 30.0;                ///< stop after this time [s], > 0
  double tolerance = 0.0;                ///< stop when ‖x − target‖ ≤ tolerance [original units]; 0 = never
  Integrator integrator = Integrator::Rk4;  ///< scheme
};

/// A reproduced motion.
struct Trajectory {
  std::vector<double> t;                 ///< time stamps [s], starting at 0
  Eigen::MatrixXd x;                     ///< d×N positions [original units]
  Eigen::MatrixXd xd;                    ///< d×N velocities f(x) [original units/s]
  bool converged = false;                ///< ‖x − target‖ ≤ tolerance reached (always false if tolerance = 0)
  double time_to_converge = std::numeric_limits<double>::infinity();  ///< first t with ‖x − target‖ ≤ tol [s]
};

/// Integrates ẋ = f(x) from x0 with a fixed step until max_time or convergence. Throws Error on bad options.
Trajectory reproduce(const DsEvaluator& ds, const Eigen::VectorXd& x0, const ReproduceOptions& options = {});

/// Integrates on a given time grid (e.g. a demonstration's own stamps): x at every t[j], x(t[0]) = x0.
Trajectory reproduce_on_grid(const DsEvaluator& ds, const Eigen::VectorXd& x0, const std::vector<double>& t,
                             Integrator integrator = Integrator::Euler);

}  // namespace pbd::seds
