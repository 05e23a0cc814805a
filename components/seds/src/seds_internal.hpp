// Internal to the SEDS trainer (seds_train.cpp, seds_ipopt.cpp): evaluation bookkeeping shared by the
// back ends — evaluation counting, best-feasible tracking, progress, time/evaluation budget, cancellation.
#pragma once

#include "pbd/seds/seds.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

namespace pbd::seds::detail {

class Tracker {
public:
  Tracker(SedsProblem& p, const SedsOptions& o, const ProgressCallback& cb)
      : prob_(p), opt_(o), cb_(cb), start_(std::chrono::steady_clock::now()) {}

  /// Cost (and gradient if grad) at x; updates the best feasible point. Sets stop() when a budget ran out.
  double eval(const Eigen::Map<const Eigen::VectorXd>& x, Eigen::VectorXd* grad) {
    xbuf_ = x;
    const double J = prob_.evaluate(xbuf_, grad);
    ++evaluations_;
    ++run_evaluations_;
    last_cost_ = J;
    last_violation_ = violation(xbuf_);
    if (std::isfinite(J) && last_violation_ <= feasibility_slack() && J < best_cost_) {
      best_cost_ = J;
      best_ = xbuf_;
    }
    if (run_eval_limit_ > 0 && run_evaluations_ >= run_eval_limit_) stop_eval_ = true;
    if (opt_.time_limit_s > 0 && elapsed() >= opt_.time_limit_s) stop_time_ = true;
    return J;
  }

  /// max_k max(0, λ_max(B_k) + δ) — always the eigenvalue measure, whatever constraint form the solver
  /// sees (ConstraintForm::Minors constraints are scaled minors, not eigenvalues); 0 for Parametrised.
  double violation(const Eigen::VectorXd& x) const {
    if (prob_.num_constraints() == 0) return 0.0;
    const double lam = prob_.stability_margin(x);
    return std::isfinite(lam) ? std::max(0.0, lam + opt_.margin) : std::numeric_limits<double>::infinity();
  }
  /// A point counts as feasible when max_k c_k ≤ δ/2, i.e. λ_max ≤ −δ/2 < 0 (strictly stable).
  double feasibility_slack() const { return 0.5 * opt_.margin; }

  /// Report progress; returns false when the callback asked to stop (sets cancelled()).
  bool report(int iteration, double cost, double violation) {
    if (!cb_) return true;
    SedsProgress p;
    p.run = run_;
    p.iteration = iteration;
    p.evaluations = evaluations_;
    p.cost = cost;
    p.best_feasible_cost = best_cost_;
    p.max_violation = violation;
    p.elapsed_s = elapsed();
    if (!cb_(p)) cancelled_ = true;
    return !cancelled_;
  }

  void start_run(int run, int eval_limit) {
    run_ = run;
    run_evaluations_ = 0;
    run_eval_limit_ = eval_limit;
    stop_eval_ = false;
  }
  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  double remaining_s() const { return opt_.time_limit_s > 0 ? opt_.time_limit_s - elapsed() : 0.0; }
  bool stop() const { return cancelled_ || stop_eval_ || stop_time_; }
  bool cancelled() const { return cancelled_; }
  bool time_up() const { return stop_time_; }
  bool eval_limit_hit() const { return stop_eval_; }
  bool has_best() const { return best_.size() > 0; }
  const Eigen::VectorXd& best() const { return best_; }
  double best_cost() const { return best_cost_; }
  double last_cost() const { return last_cost_; }
  double last_violation() const { return last_violation_; }
  int evaluations() const { return evaluations_; }
  int run_evaluations() const { return run_evaluations_; }
  SedsProblem& problem() { return prob_; }
  const SedsOptions& options() const { return opt_; }

private:
  SedsProblem& prob_;
  const SedsOptions& opt_;
  const ProgressCallback& cb_;
  std::chrono::steady_clock::time_point start_;
  Eigen::VectorXd xbuf_, best_;
  double best_cost_ = std::numeric_limits<double>::infinity();
  double last_cost_ = 0, last_violation_ = 0;
  int evaluations_ = 0, run_evaluations_ = 0, run_eval_limit_ = 0, run_ = 0;
  bool cancelled_ = false, stop_eval_ = false, stop_time_ = false;
};

/// How one optimisation run ended.
struct RunOutcome {
  enum Kind { Converged, Limit, Stopped, Failed } kind = Failed;
  std::string message;        ///< solver's own words ("ipopt: Solve_Succeeded", "nlopt: FTOL_REACHED")
  Eigen::VectorXd x;          ///< the solver's final point
  int iterations = 0;         ///< iterations of this run (NLopt: evaluations)
};

#ifdef PBD_WITH_IPOPT
/// One Ipopt run from x0 (exact gradients and constraint Jacobian, limited-memory Hessian).
RunOutcome run_ipopt(Tracker& tracker, const Eigen::VectorXd& x0, int max_iterations);
#endif

}  // namespace pbd::seds::detail
