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
// Cost+gradient pass: for d = 2 and 3 one fused pass over the points with fixed-size inner loops (logits, softmax,
// moments; for MSE also A_k x, the error and Σ h e xᵀ), for other d two GEMMs over precomputed data features; then
// the per-component chain rule. The fused passes skip a component at a point where its log-weight is more than 40
// below the point's largest (weight < e⁻⁴⁰: below the rounding of the sum), which made a pass 2.4× cheaper
// (2-D K = 6 ≈ 0.1 ms, 3-D K = 8 ≈ 0.17 ms for ~1800 points). Arithmetic per pass: flops_per_evaluation() (every
// component at every point: an upper bound). End-to-end figures (CPU and wall, load stated): docs/benchmarks.md.
// Defaults, measured on HelloWorld (split 4/3, K by cross-validation; docs/results_datasets.md table 1, summarised
// in docs/benchmarks.md "Defaults by measurement"): likelihood, Parametrised, Solver::Auto = NLopt L-BFGS — the
// lowest mean held-out SEA of the six cost × mode pairs (44.1 cm² vs 44.7–53.1), 4× faster than the SLSQP modes
// (no dense O(n³) work per iteration); its held-out Vrmse is the highest of them (1.34 cm/s vs 1.09–1.28: MSE with
// Parametrised is the best on Vrmse, `objective = Mse`). Against the previous defaults (constraint, SLSQP, K by
// BIC, all samples, no shaping), re-run: test Vrmse −38 %, SEA −38 % on HelloWorld. Known weakness of L-BFGS on the
// parametrised MSE problem: on a system with a strong local swirl it stopped at J 3.2e-3 where SLSQP on the same
// parametrisation reached 5.5e-6 (tests: SedsTrain.LearnsAKnownNonlinearSystem...; the constraint mode is used there).
// A run that ends at an unstable point gets its A_k clamped (project_feasible); that point competes with the best
// feasible iterate (SedsOptions::repair_infeasible).
// Stability constraint forms (SedsOptions::constraint_form; Constraint and Lyapunov modes), B_k as above + δI:
//  * Eigenvalue (default): K constraints λ_max(B_k) ≤ 0 — non-smooth where the top eigenvalue is repeated
//    (the SEDS initial guess makes every A_k diagonal, often with near-equal entries).
//  * Minors: K·d smooth constraints by Sylvester's criterion, for i = 1..d on the leading i×i block B_i:
//    −(−1)^i det(B_i) / (‖B_i‖²_F/i + 1)^{i/2} ≤ 0 (dimensionless, ≈ the product of i eigenvalues over their RMS^i;
//    the "+1" keeps it smooth and unsaturated near B_i = 0 in normalised units). Exact Jacobian through the
//    cofactor matrix (valid at singular B_i). Feasibility is always judged by the eigenvalue test.
// Solver choice, re-measured with the Minors form (7×1000-point synthetic 2-D S/C shapes, preprocess + EM,
// Constraint mode, wall seconds on a shared 2-core machine running two fits at a time, 1000 Ipopt iterations /
// NLopt evaluations cap;
// Ipopt with μ₀ = 1e-3 and scalar2 L-BFGS initialisation, see seds_ipopt.cpp):
//                       SLSQP (Eigenvalue)            Ipopt (Minors)                   [Ipopt, old options]
//    S lik K=4          1.05 s  642 ev  J −5.417      5.5 s 1098 ev  J −4.469 (cap)     −1.44, ended infeasible
//    S lik K=6          0.76 s  378 ev  J −4.406      6.6 s 1070 ev  J −4.834 (cap)     Eigenvalue −2.73, Minors −3.67
//    S mse K=4          0.44 s  391 ev  J 0.004735    5.3 s 1156 ev  J 0.004734 (cap)
//    S mse K=6          1.16 s  606 ev  J 0.003551    6.6 s 1198 ev  J 0.003973 (cap)
//    C lik K=4          0.52 s  387 ev  J −6.512      2.4 s 1090 ev  J −5.323 (cap)
//    C lik K=6          1.22 s  451 ev  J −7.177      2.9 s 1026 ev  J −6.924 (cap)
//    C mse K=4          0.52 s  359 ev  J 0.001473    2.7 s 1291 ev  J 0.001478 (cap)
//    C mse K=6          1.73 s  760 ev  J 0.001402    3.2 s 1232 ev  J 0.001418 (cap)
// Every Ipopt run ended feasible but at the iteration cap, 2–9× slower than SLSQP, and better than SLSQP only
// on S lik K=6 (a different local minimum, reached after ≈ 450 iterations ≈ 3 s). The smooth form is not what
// held Ipopt back: with the same options the Eigenvalue form gave J −4.811 on S lik K=6 (Minors −4.834); the
// options made the difference (μ₀ = 0.1 kept it 100+ iterations at μ = 0.1 with 7–10 backtracks each). Also tried
// (S lik K=4, 1000 iterations): L-BFGS history 50 J −5.14 in 10 s; adaptive μ −4.35; no NLP scaling with
// μ₀ = 1e-4 −4.25; SR1 updates −3.79. SLSQP with Minors: the same costs as with Eigenvalue (−4.406, −5.418,
// MSE 0.003546) except C lik K=6 −6.512 (another local minimum). So the constrained modes keep SLSQP and the
// Eigenvalue form; Ipopt (quasi-Newton only: no dense BFGS in Ipopt 3.11) converges too slowly here.
// Ipopt + Minors + Likelihood + Lyapunov can lose feasibility in its first iterations on small data sets; the
// repair of its end point (project_feasible) or a feasible iterate then still improves on the start.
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
  Auto,              ///< NLopt L-BFGS (Parametrised) / NLopt SLSQP (Constraint, Lyapunov): fastest and best
                     ///< measured; Ipopt (L-BFGS Hessian), either constraint form, was 2–9× slower and
                     ///< stopped at its iteration cap, mostly at worse costs (table above). SLSQP's own dense
                     ///< work grows as n³ in the number of parameters (2-D K = 6: half of a fit's instructions;
                     ///< 3-D K = 8: most of them), L-BFGS's as n·evaluations.
  Ipopt,             ///< Ipopt interior point, exact gradients, limited-memory (L-BFGS) Hessian
  NloptSlsqp,        ///< NLopt LD_SLSQP (sequential quadratic programming, gradients)
  NloptMma,          ///< NLopt LD_MMA (method of moving asymptotes, gradients)
  NloptCcsaq,        ///< NLopt LD_CCSAQ (conservative convex separable quadratic approximations, gradients)
  NloptAuglagLbfgs,  ///< NLopt AUGLAG (augmented Lagrangian) with LD_LBFGS as the local solver
  NloptLbfgs,        ///< NLopt LD_LBFGS: unconstrained, StabilityMode::Parametrised only
  NloptCobyla,       ///< NLopt LN_COBYLA (derivative free, nonlinear inequality constraints)
  NloptBobyqa        ///< NLopt LN_BOBYQA (derivative free, no nonlinear constraints): Parametrised only
};

/// How the stability condition B_k ≺ 0 (B_k = A_k + A_kᵀ + δI, Lyapunov: A_kᵀP + PA_k + δI) is handed to a
/// constrained solver (ignored for StabilityMode::Parametrised).
enum class ConstraintForm {
  Eigenvalue,  ///< K constraints λ_max(B_k) ≤ 0: exact, but non-smooth where the top eigenvalue is repeated
  Minors       ///< K·d smooth constraints (Sylvester): −(−1)^i det(B_{1..i}) / (‖B_{1..i}‖²_F/i + 1)^{i/2} ≤ 0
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
  StabilityMode stability = StabilityMode::Parametrised;  ///< how stability is imposed (default by measurement:
                                                  ///< docs/benchmarks.md, "Defaults by measurement")
  ConstraintForm constraint_form = ConstraintForm::Eigenvalue;  ///< constraint form for Constraint/Lyapunov
  Solver solver = Solver::Auto;                   ///< back end (see Solver)
  int max_iterations = 1000;   ///< per run; Ipopt iterations; NLopt (no iteration notion): objective evaluations. ≥ 1
  int max_evaluations = 0;     ///< per run, objective evaluations; 0 = automatic (derivative-free: 50·max_iterations)
  double tolerance = 1e-6;     ///< relative cost tolerance (NLopt ftol_rel; Ipopt tol); > 0 (1e-7 cost 10–60 % more
                               ///< evaluations for no better held-out error: measured)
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
  bool repair_infeasible = true;  ///< a run that ends at an unstable point: try that point with its A_k clamped
                               ///< (SedsProblem::project_feasible) as a candidate besides the best feasible iterate
  int lbfgs_memory = 0;        ///< NLopt vector storage: the L-BFGS history (LD_LBFGS, AUGLAG's inner L-BFGS); 0 = NLopt's
                               ///< default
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
              double margin = 1e-4, double eps = 1e-6, ConstraintForm form = ConstraintForm::Eigenvalue);
  ~SedsProblem();
  SedsProblem(SedsProblem&&) noexcept;
  SedsProblem& operator=(SedsProblem&&) noexcept;

  int num_parameters() const;   ///< size of θ
  int num_constraints() const;  ///< Constraint/Lyapunov: K (Eigenvalue form) or K·d (Minors, k-major); Parametrised: 0
  ConstraintForm constraint_form() const;
  int k() const;                ///< number of components
  int dim() const;              ///< d
  Objective objective() const;
  StabilityMode mode() const;

  /// θ from a GMM over [ξ; ξ̇] (its μ_ξ̇ is ignored, A_k = Σ_ξ̇ξ Σ_ξ^{-1}) and a Lyapunov P (empty = I).
  /// For Parametrised, A_k's symmetric part is clamped to ≤ −δ/2 if needed.
  Eigen::VectorXd pack(const Gmm& joint, const Eigen::MatrixXd& P = {}) const;
  /// Cost J(θ); if grad != nullptr it receives ∂J/∂θ (resized to num_parameters()). One pass over the data.
  /// Where the cost is not finite (a covariance that is not positive definite, overflow) it returns +inf and
  /// sets *grad to zeros (size num_parameters()), so a solver never reads a stale or unsized gradient.
  double evaluate(const Eigen::VectorXd& theta, Eigen::VectorXd* grad = nullptr);
  /// Arithmetic of one evaluate() (the flop count benchmarks compare with the machine's peak): multiply-adds count 2,
  /// exp and log 20 each; the per-point passes plus the per-component work (factorisations, chain rule), no memory
  /// traffic. With gradient = false only the cost. Counts every component at every point: the fused passes (d = 2, 3)
  /// skip negligible weights, so this is an upper bound of what they execute.
  double flops_per_evaluation(bool gradient = true) const;
  /// c(θ) ≤ 0 (num_constraints() values); if jac != nullptr it receives the m×n Jacobian. Nothing for Parametrised.
  void constraints(const Eigen::VectorXd& theta, Eigen::VectorXd& c, Eigen::MatrixXd* jac = nullptr) const;
  /// max_k λ_max(A_k + A_kᵀ) (Lyapunov: of A_kᵀP + PA_k) at θ — < 0 means globally asymptotically stable.
  double stability_margin(const Eigen::VectorXd& theta) const;
  /// Model at θ (normalised coordinates; target/scale/units/frame from the training set).
  DsModel to_model(const Eigen::VectorXd& theta) const;
  /// Joint GMM over [ξ; ξ̇] at θ.
  Gmm to_joint(const Eigen::VectorXd& theta) const;
  /// The nearest stable point by a change of the A_k only (Constraint/Lyapunov; Parametrised θ is returned as is):
  /// in the coordinates where V = ‖x̃‖² (x̃ = Lᵀx, P = LLᵀ), the symmetric part of each A_k gets its eigenvalues clamped
  /// so that λ_max(A_k + A_kᵀ) (or of A_kᵀP + P A_k) ≤ −margin; the rotation (skew) part, the gating and, for the
  /// likelihood, the conditional covariance of ξ̇ given ξ are kept. The trainer uses it when a solver ends infeasible.
  Eigen::VectorXd project_feasible(const Eigen::VectorXd& theta) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pbd::seds
