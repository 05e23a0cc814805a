// pbd::seds — SEDS optimisation: fit a globally stable DS ẋ = Σ_k h_k(x) A_k x to training data.
//
// Model (normalised coordinates, target at the origin): a GMM over [ξ; ξ̇] whose velocity means are
// tied to the position means, μ_ξ̇^k = A_k μ_ξ^k (so b_k = 0), and A_k = Σ_ξ̇ξ^k (Σ_ξ^k)^{-1}.
//
// Costs (both with exact analytic gradients, cost and gradient in one vectorised pass):
//  * Objective::Likelihood  J = −(1/T) Σ_t log Σ_k π_k N([ξ_t; ξ̇_t]; [μ_ξ^k; A_k μ_ξ^k], Σ^k)
//  * Objective::Mse         J = (1/2T) Σ_t ‖f(ξ_t) − ξ̇_t‖²
// Priors are always a softmax over K free logits (exact gradient, no normalisation constraint).
//
// Parametrisations (θ, per component k unless noted; "lower" = lower-triangular incl. diagonal; the
// Cholesky factors L, L_ξ, N, Q store log L_ii on the diagonal, so they are positive and the problem is
// invariant to the scale of each variance; M and S are stored plainly):
//  * Likelihood + Constraint/Lyapunov: logit, μ_ξ (d), lower Cholesky L of the full 2d×2d Σ = L Lᵀ + εI.
//  * Likelihood + Parametrised: logit, μ_ξ, lower L_ξ (Σ_ξ = L Lᵀ + εI), lower M, strictly-upper S,
//    lower N; A = −(M Mᵀ + ε_A I) + (S − Sᵀ), Σ_ξ̇ξ = A Σ_ξ, Σ_ξ̇ = A Σ_ξ Aᵀ + N Nᵀ + εI.
//  * Mse + Constraint/Lyapunov: logit, μ_ξ, lower L_ξ, A (d×d, column-major) directly.
//  * Mse + Parametrised: logit, μ_ξ, lower L_ξ, M, S as above (Σ_ξ̇ is never estimated by MSE).
//  * Lyapunov adds one global lower Q (d×d): P = d·(Q Qᵀ + εI)/tr(Q Qᵀ + εI)  (so tr P = d, P ≻ 0).
// Stability (δ = SedsOptions::margin):
//  * Constraint:   c_k = λ_max(A_k + A_kᵀ) + δ ≤ 0, gradient of the simple eigenvalue vᵀ(∂B)v.
//                  (If the largest eigenvalue is repeated the gradient is a valid subgradient only.)
//  * Parametrised: λ_max(A_k + A_kᵀ) = −2(λ_min(M Mᵀ) + ε_A) ≤ −δ by construction (ε_A = δ/2); no constraints.
//  * Lyapunov:     c_k = λ_max(A_kᵀ P + P A_k) + δ ≤ 0; V(x̃) = x̃ᵀ P x̃.
//
// Measured (synthetic S-shape, 7 demos × 1000 points, 2-D, K = 6, 500 evaluations, on a shared 2-core machine
// under load, process CPU time): likelihood SLSQP 0.75 s, Parametrised L-BFGS 0.69 s; MSE SLSQP 0.74 s,
// L-BFGS 0.82 s; K = 4 likelihood 0.31 s. One cost+gradient pass over 7000 points ≈ 1 ms before the
// feature-GEMM rewrite (18.7 M instructions per pass averaged over lik/MSE × Constraint/Parametrised, K = 6,
// callgrind), 9.7 M after.
// Ipopt is NOT the default (re-measured, same problem, K = 6, under load): Ipopt (limited-memory Hessian)
// hit its 1000-iteration cap with 3000–8000 evaluations, 9–19 s, and reached worse costs (likelihood
// J −4.12 vs −4.41 SLSQP; MSE 0.00416 vs 0.00355) than SLSQP (0.6 s / 348 evaluations, 1.4–2 s / 921).
// Tuning tried (mu_strategy adaptive, limited_memory_max_history 6/20, acceptable_obj_change_tol with
// acceptable_iter 10, constr_viol_tol δ/4) did not close the gap (best: MSE 6.8 s, J 0.00395; likelihood
// constraint runs still ended infeasible or at the cap) and adaptive μ broke Likelihood+Lyapunov.
#pragma once

#include "pbd/seds/gmm.hpp"
#include "pbd/seds/types.hpp"

#include <Eigen/Dense>

#include <functional>
#include <memory>
#include <string>

namespace pbd::seds {

/// Optimisation back end.
enum class Solver {
  Auto,              ///< NLopt SLSQP (Constraint, Lyapunov) / NLopt L-BFGS (Parametrised): fastest and best
                     ///< measured; Ipopt (L-BFGS Hessian) was 3–10× slower and often ended infeasible
  Ipopt,             ///< Ipopt interior point, exact gradients, limited-memory (L-BFGS) Hessian
  NloptSlsqp,        ///< NLopt LD_SLSQP (sequential quadratic programming, gradients)
  NloptMma,          ///< NLopt LD_MMA (method of moving asymptotes, gradients)
  NloptCcsaq,        ///< NLopt LD_CCSAQ (conservative convex separable quadratic approximations, gradients)
  NloptAuglagLbfgs,  ///< NLopt AUGLAG (augmented Lagrangian) with LD_LBFGS as the local solver
  NloptLbfgs,        ///< NLopt LD_LBFGS: unconstrained, StabilityMode::Parametrised only
  NloptCobyla,       ///< NLopt LN_COBYLA (derivative free, nonlinear inequality constraints)
  NloptBobyqa        ///< NLopt LN_BOBYQA (derivative free, no nonlinear constraints): Parametrised only
};

/// Outcome of a training run. The model in a result is stable whenever status != Failed.
enum class TrainStatus {
  Converged,               ///< the solver met its tolerance at a feasible point
  IterationLimit,          ///< iteration, evaluation or time budget used up; the point is feasible
  Cancelled,               ///< the progress callback asked to stop; best feasible point returned
  InfeasibleBestFeasible,  ///< the solver ended at an infeasible point: the best feasible iterate is returned
  Failed                   ///< no feasible (stable) point found or the solver broke down: model is empty
};

/// Human-readable name of a status ("converged", ...), of a solver ("ipopt", "nlopt:slsqp", ...).
const char* to_string(TrainStatus s);
const char* to_string(Solver s);
/// Parse a solver name as printed by to_string(Solver) ("auto" too); throws Error on an unknown name.
Solver solver_from_string(const std::string& name);

/// Options of train_seds(). All lengths/velocities are in normalised units (see types.hpp).
struct SedsOptions {
  Objective objective = Objective::Likelihood;    ///< cost to minimise
  StabilityMode stability = StabilityMode::Constraint;  ///< how stability is imposed
  Solver solver = Solver::Auto;                   ///< back end (see Solver)
  int max_iterations = 1000;   ///< per run; Ipopt iterations; NLopt (no iteration notion): objective evaluations. ≥ 1
  int max_evaluations = 0;     ///< per run, objective evaluations; 0 = automatic (derivative-free: 50·max_iterations)
  double tolerance = 1e-7;     ///< relative cost tolerance (NLopt ftol_rel; Ipopt tol); > 0
  double xtol_rel = 1e-9;      ///< NLopt relative parameter tolerance; ≥ 0
  double constraint_tolerance = 1e-8;  ///< allowed constraint violation at the solver level (NLopt tol, Ipopt constr_viol_tol); ≥ 0
  double initial_step = 0.0;   ///< NLopt initial step (report §7.5) on every parameter; 0 = NLopt's heuristic
  int restarts = 0;            ///< repeated optimisation (report §7.5.1): restart from the last result this many times; ≥ 0
  double restart_step_factor = 0.5;  ///< initial_step multiplied by this at each restart (when initial_step > 0); > 0
  double restart_jitter = 0.0; ///< relative random perturbation of the parameters before each restart; ≥ 0
  double margin = 1e-4;        ///< δ: require λ_max(A_k + A_kᵀ) (or of A_kᵀP + PA_k) ≤ −δ; > 0
  double cov_regularisation = 1e-6;  ///< ε added to every covariance diagonal (normalised units²); > 0
  double time_limit_s = 0.0;   ///< wall-clock limit for the whole call [s]; 0 = none
  unsigned seed = 1;           ///< seeds NLopt's internal random numbers and the restart jitter
  bool seds_initialisation = true;  ///< apply seds_initial_guess() (gmm.hpp, min_rate = max(1e-3, margin)) to the given GMM
};

/// One progress report (per iteration for Ipopt, per objective evaluation for NLopt).
struct SedsProgress {
  int run = 0;                 ///< 0 for the first optimisation, r for the r-th restart
  int iteration = 0;           ///< iteration within the run (NLopt: evaluation within the run)
  int evaluations = 0;         ///< objective evaluations so far, all runs
  double cost = 0.0;           ///< current cost J
  double best_feasible_cost = 0.0;  ///< lowest cost of a feasible point seen so far
  double max_violation = 0.0;  ///< max_k max(0, c_k) at the current point (0 when feasible)
  double elapsed_s = 0.0;      ///< wall-clock time since the start of train_seds [s]
};
/// Return false to stop training (status Cancelled; the best feasible point is returned).
using ProgressCallback = std::function<bool(const SedsProgress&)>;

/// Result of train_seds(): a value, never an unstable model.
struct SedsResult {
  DsModel model;               ///< the trained model (empty: k() == 0 when status == Failed)
  Gmm joint;                   ///< the final GMM over [ξ; ξ̇] (2d); for Mse Σ_ξ̇ = A Σ_ξ Aᵀ + εI is not estimated
  TrainStatus status = TrainStatus::Failed;
  std::string message;         ///< what happened, in one or two sentences
  std::string solver;          ///< e.g. "ipopt", "nlopt:slsqp"
  int iterations = 0;          ///< total iterations, all runs (NLopt: evaluations)
  int evaluations = 0;         ///< total objective evaluations (cost+gradient counts once), all runs
  int runs = 0;                ///< optimisation runs done (1 + restarts done)
  double seconds = 0.0;        ///< wall-clock training time [s]
  double initial_cost = 0.0;   ///< J at the start point
  double final_cost = 0.0;     ///< J of the returned model
  int num_parameters = 0;      ///< size of θ
  double stability_margin = 0.0;  ///< = model.stability_margin: max_k λ_max(A_k+A_kᵀ) (or P-form); < 0
};

/// Train a SEDS model. `initial` is a GMM over [ξ; ξ̇] (dimension 2·data.dim()), usually from EM.
/// Throws Error only for bad setup (empty/inconsistent data, wrong GMM dimension, invalid option,
/// a solver that cannot handle the stability mode); every optimisation outcome is a SedsResult.
SedsResult train_seds(const TrainingSet& data, const Gmm& initial, const SedsOptions& options = {},
                      const ProgressCallback& progress = {});

/// The optimisation problem itself: parameter vector θ ↔ model, cost + exact gradient, constraints +
/// exact Jacobian. Exposed for tests, benchmarks and custom solvers. Not thread-safe (one workspace).
class SedsProblem {
public:
  /// data: normalised training set; margin δ; eps: covariance regularisation ε.
  SedsProblem(const TrainingSet& data, Objective objective, StabilityMode mode, int k,
              double margin = 1e-4, double eps = 1e-6);
  ~SedsProblem();
  SedsProblem(SedsProblem&&) noexcept;
  SedsProblem& operator=(SedsProblem&&) noexcept;

  int num_parameters() const;   ///< size of θ
  int num_constraints() const;  ///< K for Constraint/Lyapunov, 0 for Parametrised
  int k() const;                ///< number of components
  int dim() const;              ///< d
  Objective objective() const;
  StabilityMode mode() const;

  /// θ from a GMM over [ξ; ξ̇] (its μ_ξ̇ is ignored, A_k = Σ_ξ̇ξ Σ_ξ^{-1}) and a Lyapunov P (empty = I).
  /// For Parametrised, A_k's symmetric part is clamped to ≤ −δ/2 if needed.
  Eigen::VectorXd pack(const Gmm& joint, const Eigen::MatrixXd& P = {}) const;
  /// Cost J(θ); if grad != nullptr it receives ∂J/∂θ (resized). One pass over the data.
  double evaluate(const Eigen::VectorXd& theta, Eigen::VectorXd* grad = nullptr);
  /// c_k(θ) ≤ 0 (K values); if jac != nullptr it receives the K×n Jacobian. Nothing for Parametrised.
  void constraints(const Eigen::VectorXd& theta, Eigen::VectorXd& c, Eigen::MatrixXd* jac = nullptr) const;
  /// max_k λ_max(A_k + A_kᵀ) (Lyapunov: of A_kᵀP + PA_k) at θ — < 0 means globally asymptotically stable.
  double stability_margin(const Eigen::VectorXd& theta) const;
  /// Model at θ (normalised coordinates; target/scale/units/frame from the training set).
  DsModel to_model(const Eigen::VectorXd& theta) const;
  /// Joint GMM over [ξ; ξ̇] at θ.
  Gmm to_joint(const Eigen::VectorXd& theta) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::seds
