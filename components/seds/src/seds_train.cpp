// SEDS trainer: option checks, NLopt back ends, restarts, best-feasible bookkeeping, final stability check.
#include "seds_internal.hpp"

#include "pbd/seds/ds.hpp"
#include "pbd/seds/gmm.hpp"

#include <nlopt.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <random>
#include <sstream>

namespace pbd::seds {

const char* to_string(TrainStatus s) {
  switch (s) {
    case TrainStatus::Converged: return "converged";
    case TrainStatus::IterationLimit: return "iteration limit";
    case TrainStatus::Cancelled: return "cancelled";
    case TrainStatus::InfeasibleBestFeasible: return "infeasible end, best feasible iterate returned";
    case TrainStatus::Failed: return "failed";
  }
  return "?";
}

const char* to_string(Solver s) {
  switch (s) {
    case Solver::Auto: return "auto";
    case Solver::Ipopt: return "ipopt";
    case Solver::NloptSlsqp: return "nlopt:slsqp";
    case Solver::NloptMma: return "nlopt:mma";
    case Solver::NloptCcsaq: return "nlopt:ccsaq";
    case Solver::NloptAuglagLbfgs: return "nlopt:auglag-lbfgs";
    case Solver::NloptLbfgs: return "nlopt:lbfgs";
    case Solver::NloptCobyla: return "nlopt:cobyla";
    case Solver::NloptBobyqa: return "nlopt:bobyqa";
  }
  return "?";
}

Solver solver_from_string(const std::string& name) {
  for (Solver s : {Solver::Auto, Solver::Ipopt, Solver::NloptSlsqp, Solver::NloptMma, Solver::NloptCcsaq,
                   Solver::NloptAuglagLbfgs, Solver::NloptLbfgs, Solver::NloptCobyla, Solver::NloptBobyqa}) {
    if (name == to_string(s)) return s;
  }
  throw Error("SEDS: unknown solver '" + name +
              "' (expected auto, ipopt, nlopt:slsqp, nlopt:mma, nlopt:ccsaq, nlopt:auglag-lbfgs, nlopt:lbfgs, "
              "nlopt:cobyla or nlopt:bobyqa)");
}

namespace {

using detail::RunOutcome;
using detail::Tracker;

const char* mode_name(StabilityMode m) {
  switch (m) {
    case StabilityMode::Constraint: return "Constraint";
    case StabilityMode::Parametrised: return "Parametrised";
    case StabilityMode::Lyapunov: return "Lyapunov";
  }
  return "?";
}

void check_options(const SedsOptions& o) {
  auto bad = [](const std::string& field, double v, const std::string& limit) {
    std::ostringstream s;
    s << "SEDS option " << field << " = " << v << " is invalid (must be " << limit << ")";
    throw Error(s.str());
  };
  if (o.max_iterations < 1) bad("max_iterations", o.max_iterations, "≥ 1");
  if (o.max_evaluations < 0) bad("max_evaluations", o.max_evaluations, "≥ 0");
  if (!(o.tolerance > 0)) bad("tolerance", o.tolerance, "> 0");
  if (!(o.xtol_rel >= 0)) bad("xtol_rel", o.xtol_rel, "≥ 0");
  if (!(o.constraint_tolerance >= 0)) bad("constraint_tolerance", o.constraint_tolerance, "≥ 0");
  if (!(o.initial_step >= 0)) bad("initial_step", o.initial_step, "≥ 0");
  if (o.restarts < 0) bad("restarts", o.restarts, "≥ 0");
  if (!(o.restart_step_factor > 0)) bad("restart_step_factor", o.restart_step_factor, "> 0");
  if (!(o.restart_jitter >= 0)) bad("restart_jitter", o.restart_jitter, "≥ 0");
  if (!(o.margin > 0) || !(o.margin < 1)) bad("margin", o.margin, "in (0, 1)");
  if (!(o.cov_regularisation > 0)) bad("cov_regularisation", o.cov_regularisation, "> 0");
  if (!(o.time_limit_s >= 0)) bad("time_limit_s", o.time_limit_s, "≥ 0 (0 = no limit)");
  if (o.lbfgs_memory < 0) bad("lbfgs_memory", o.lbfgs_memory, "≥ 0 (0 = NLopt's default)");
}

Solver resolve(Solver s, StabilityMode mode) {
  // Measured on 7×1000-point 2-D problems (see seds.hpp): SLSQP / L-BFGS reach lower costs in 2–10× less
  // time than Ipopt's limited-memory interior point, with either constraint form (Eigenvalue or Minors).
  if (s != Solver::Auto) return s;
  return mode == StabilityMode::Parametrised ? Solver::NloptLbfgs : Solver::NloptSlsqp;
}

bool derivative_free(Solver s) { return s == Solver::NloptCobyla || s == Solver::NloptBobyqa; }

// ---- NLopt -----------------------------------------------------------------------------------------------

struct NloptCtx {
  Tracker* t;
  nlopt_opt opt;
  Eigen::VectorXd grad, c;
  Eigen::MatrixXd jac;
};

double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* ctx = static_cast<NloptCtx*>(data);
  const Eigen::Map<const Eigen::VectorXd> xm(x, n);
  double J;
  if (grad) {
    J = ctx->t->eval(xm, &ctx->grad);
    std::copy(ctx->grad.data(), ctx->grad.data() + n, grad);
  } else {
    J = ctx->t->eval(xm, nullptr);
  }
  if (!std::isfinite(J)) J = HUGE_VAL;
  if (!ctx->t->report(ctx->t->run_evaluations(), J, ctx->t->last_violation()) || ctx->t->stop())
    nlopt_force_stop(ctx->opt);
  return J;
}

void nlopt_constraints(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* ctx = static_cast<NloptCtx*>(data);
  const Eigen::VectorXd xv = Eigen::Map<const Eigen::VectorXd>(x, n);
  ctx->t->problem().constraints(xv, ctx->c, grad ? &ctx->jac : nullptr);
  for (unsigned k = 0; k < m; ++k) result[k] = ctx->c[k];
  if (grad)  // NLopt wants grad[k*n + j] = ∂c_k/∂x_j (row-major m×n)
    for (unsigned k = 0; k < m; ++k)
      for (unsigned j = 0; j < n; ++j) grad[k * n + j] = ctx->jac(k, j);
}

const char* nlopt_result_name(nlopt_result r) {
  switch (r) {
    case NLOPT_SUCCESS: return "SUCCESS";
    case NLOPT_STOPVAL_REACHED: return "STOPVAL_REACHED";
    case NLOPT_FTOL_REACHED: return "FTOL_REACHED";
    case NLOPT_XTOL_REACHED: return "XTOL_REACHED";
    case NLOPT_MAXEVAL_REACHED: return "MAXEVAL_REACHED";
    case NLOPT_MAXTIME_REACHED: return "MAXTIME_REACHED";
    case NLOPT_FAILURE: return "FAILURE";
    case NLOPT_INVALID_ARGS: return "INVALID_ARGS";
    case NLOPT_OUT_OF_MEMORY: return "OUT_OF_MEMORY";
    case NLOPT_ROUNDOFF_LIMITED: return "ROUNDOFF_LIMITED";
    case NLOPT_FORCED_STOP: return "FORCED_STOP";
    default: return "unknown";
  }
}

RunOutcome run_nlopt(Tracker& t, Solver solver, const Eigen::VectorXd& x0, int max_evals, double step) {
  const SedsOptions& o = t.options();
  SedsProblem& p = t.problem();
  const unsigned n = static_cast<unsigned>(p.num_parameters());
  const unsigned m = static_cast<unsigned>(p.num_constraints());
  nlopt_algorithm alg = NLOPT_LD_SLSQP;
  switch (solver) {
    case Solver::NloptSlsqp: alg = NLOPT_LD_SLSQP; break;
    case Solver::NloptMma: alg = NLOPT_LD_MMA; break;
    case Solver::NloptCcsaq: alg = NLOPT_LD_CCSAQ; break;
    case Solver::NloptAuglagLbfgs: alg = m > 0 ? NLOPT_AUGLAG : NLOPT_LD_LBFGS; break;
    case Solver::NloptLbfgs: alg = NLOPT_LD_LBFGS; break;
    case Solver::NloptCobyla: alg = NLOPT_LN_COBYLA; break;
    case Solver::NloptBobyqa: alg = NLOPT_LN_BOBYQA; break;
    default: break;
  }
  NloptCtx ctx{&t, nlopt_create(alg, n), {}, {}, {}};
  nlopt_opt local = nullptr;
  if (alg == NLOPT_AUGLAG) {
    local = nlopt_create(NLOPT_LD_LBFGS, n);
    nlopt_set_ftol_rel(local, o.tolerance);
    nlopt_set_xtol_rel(local, o.xtol_rel);
    nlopt_set_local_optimizer(ctx.opt, local);
  }
  nlopt_set_min_objective(ctx.opt, nlopt_objective, &ctx);
  if (m > 0) {
    std::vector<double> tol(m, o.constraint_tolerance);
    nlopt_add_inequality_mconstraint(ctx.opt, m, nlopt_constraints, &ctx, tol.data());
  }
  nlopt_set_maxeval(ctx.opt, max_evals);
  nlopt_set_ftol_rel(ctx.opt, o.tolerance);
  nlopt_set_xtol_rel(ctx.opt, o.xtol_rel);
  if (o.lbfgs_memory > 0) {
    nlopt_set_vector_storage(ctx.opt, static_cast<unsigned>(o.lbfgs_memory));
    if (local) nlopt_set_vector_storage(local, static_cast<unsigned>(o.lbfgs_memory));
  }
  if (o.time_limit_s > 0) nlopt_set_maxtime(ctx.opt, std::max(1e-3, t.remaining_s()));
  if (step > 0) nlopt_set_initial_step1(ctx.opt, step);
  std::vector<double> x(x0.data(), x0.data() + n);
  double minf = 0;
  const nlopt_result r = nlopt_optimize(ctx.opt, x.data(), &minf);
  nlopt_destroy(ctx.opt);
  if (local) nlopt_destroy(local);
  RunOutcome out;
  out.x = Eigen::Map<Eigen::VectorXd>(x.data(), n);
  out.iterations = t.run_evaluations();
  out.message = std::string("nlopt: ") + nlopt_result_name(r);
  switch (r) {
    case NLOPT_SUCCESS:
    case NLOPT_STOPVAL_REACHED:
    case NLOPT_FTOL_REACHED:
    case NLOPT_XTOL_REACHED:
    case NLOPT_ROUNDOFF_LIMITED:
      out.kind = RunOutcome::Converged;
      break;
    case NLOPT_MAXEVAL_REACHED:
    case NLOPT_MAXTIME_REACHED:
      out.kind = RunOutcome::Limit;
      break;
    case NLOPT_FORCED_STOP:
      out.kind = (t.cancelled()) ? RunOutcome::Stopped : RunOutcome::Limit;
      break;
    default:
      out.kind = RunOutcome::Failed;
  }
  return out;
}

// Independent final check on the model's own matrices, with the function model files and the evaluator's users
// use (ds.hpp: stability_margin), so the margin a result reports is the one a saved model reloads with.
double verify_margin(const DsModel& m, StabilityMode mode, bool* p_ok) {
  *p_ok = true;
  if (mode == StabilityMode::Lyapunov) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m.P, Eigen::EigenvaluesOnly);
    *p_ok = m.P.allFinite() && es.eigenvalues()(0) > 0;
  }
  return stability_margin(m);
}

}  // namespace

SedsResult train_seds(const TrainingSet& data, const Gmm& initial, const SedsOptions& o,
                      const ProgressCallback& progress) {
  check_options(o);
  const Solver solver = resolve(o.solver, o.stability);
#ifndef PBD_WITH_IPOPT
  if (solver == Solver::Ipopt) throw Error("SEDS: solver ipopt requested but pbd::seds was built without Ipopt");
#endif
  if ((solver == Solver::NloptBobyqa || solver == Solver::NloptLbfgs) && o.stability != StabilityMode::Parametrised)
    throw Error(std::string("SEDS: solver ") + to_string(solver) +
                " handles no nonlinear constraints, so it cannot impose stability mode " + mode_name(o.stability) +
                "; use stability Parametrised (stable by construction) or a constrained solver "
                "(ipopt, nlopt:slsqp, nlopt:cobyla, nlopt:mma, nlopt:ccsaq, nlopt:auglag-lbfgs)");
  const int d = data.dim();
  if (initial.dim() != 2 * d)
    throw Error("SEDS: initial GMM has dimension " + std::to_string(initial.dim()) + ", expected 2·d = " +
                std::to_string(2 * d) + " ([x; xd] of the training set)");
  if (initial.k() < 1) throw Error("SEDS: initial GMM has no component");
  const Gmm start = o.seds_initialisation ? seds_initial_guess(initial, std::max(1e-3, o.margin)) : initial;

  SedsProblem prob(data, o.objective, o.stability, start.k(), o.margin, o.cov_regularisation, o.constraint_form);
  Tracker t(prob, o, progress);
  Eigen::VectorXd x = prob.pack(start);
  SedsResult res;
  res.solver = to_string(solver);
  res.num_parameters = prob.num_parameters();
  res.initial_cost = prob.evaluate(x);
  if (!std::isfinite(res.initial_cost))
    throw Error("SEDS: the cost is not finite at the initial GMM (degenerate covariance?)");
  {
    static std::mutex srand_mutex;  // NLopt's generator is global; fits may run on several threads (train_motion)
    const std::lock_guard<std::mutex> lock(srand_mutex);
    nlopt_srand(o.seed);
  }
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> N01;

  const int eval_budget = o.max_evaluations > 0 ? o.max_evaluations
                          : derivative_free(solver) ? 50 * o.max_iterations
                          : solver == Solver::Ipopt ? 0
                                                    : o.max_iterations;
  // The start point is the first candidate.
  t.eval(Eigen::Map<const Eigen::VectorXd>(x.data(), x.size()), nullptr);
  double step = o.initial_step;
  RunOutcome last;
  bool repaired = false;  // the best feasible point is a run's repaired end point
  for (int run = 0; run <= o.restarts; ++run) {
    if (run > 0) {
      if (t.has_best()) x = t.best();
      if (o.restart_jitter > 0)
        for (int i = 0; i < x.size(); ++i) x[i] += o.restart_jitter * std::max(1e-3, std::abs(x[i])) * N01(rng);
      step *= o.restart_step_factor;
    }
    t.start_run(run, eval_budget);
#ifdef PBD_WITH_IPOPT
    if (solver == Solver::Ipopt)
      last = detail::run_ipopt(t, x, o.max_iterations);
    else
#endif
      last = run_nlopt(t, solver, x, eval_budget, step);
    res.iterations += last.iterations;
    res.runs = run + 1;
    // A run that ends infeasible (interior-point and SQP iterates need not be stable) is repaired by clamping the
    // A_k (SedsProblem::project_feasible); the repaired point competes with the best feasible iterate.
    if (o.repair_infeasible && last.x.size() == x.size() && !(t.violation(last.x) <= t.feasibility_slack())) {
      const Eigen::VectorXd xr = prob.project_feasible(last.x);
      const double before = t.best_cost();
      t.eval(Eigen::Map<const Eigen::VectorXd>(xr.data(), xr.size()), nullptr);
      if (t.best_cost() < before) repaired = true;
    }
    if (last.kind == RunOutcome::Stopped || t.cancelled() || t.time_up() || last.kind == RunOutcome::Failed) break;
  }
  res.evaluations = t.evaluations();
  res.seconds = t.elapsed();

  // Where did the solver end, and is it feasible?
  const double end_violation = last.x.size() ? t.violation(last.x) : HUGE_VAL;
  const bool end_feasible = std::isfinite(end_violation) && end_violation <= t.feasibility_slack();
  if (!t.has_best()) {
    res.status = TrainStatus::Failed;
    res.message = last.message + "; no feasible (stable) point was found";
    res.model.d = d;
    return res;
  }
  const Eigen::VectorXd& xb = t.best();
  res.model = prob.to_model(xb);
  res.model.solver = res.solver;
  res.joint = prob.to_joint(xb);
  res.final_cost = t.best_cost();
  bool p_ok = true;
  const double margin = verify_margin(res.model, o.stability, &p_ok);
  if (!(margin < 0) || !p_ok) {  // cannot happen for a tracked feasible point; never hand out an unstable model
    res.status = TrainStatus::Failed;
    std::ostringstream s;
    s << last.message << "; final stability check failed (max eigenvalue " << margin << (p_ok ? "" : ", P not ≻ 0")
      << ")";
    res.message = s.str();
    res.model = DsModel{};
    res.model.d = d;
    return res;
  }
  res.model.stability_margin = margin;
  res.stability_margin = margin;
  std::ostringstream s;
  s << last.message;
  if (t.cancelled()) {
    res.status = TrainStatus::Cancelled;
    s << "; stopped by the progress callback";
  } else if (!end_feasible || last.kind == RunOutcome::Failed) {
    res.status = TrainStatus::InfeasibleBestFeasible;
    s << "; the solver " << (last.kind == RunOutcome::Failed ? "failed" : "ended at an infeasible point")
      << " (violation " << end_violation << "), "
      << (repaired ? "its end point made stable (A_k clamped) returned" : "best feasible iterate returned");
  } else if (last.kind == RunOutcome::Converged) {
    res.status = TrainStatus::Converged;
  } else {
    res.status = TrainStatus::IterationLimit;
    if (t.time_up()) s << "; time limit " << o.time_limit_s << " s reached";
    if (t.eval_limit_hit()) s << "; evaluation limit reached";
  }
  s << "; J " << res.initial_cost << " → " << res.final_cost << ", margin " << margin << ", " << res.evaluations
    << " evaluations, " << res.runs << " run(s)";
  res.message = s.str();
  return res;
}

}  // namespace pbd::seds
