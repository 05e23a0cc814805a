// Ipopt back end of the SEDS trainer: a TNLP with exact cost gradient and constraint Jacobian
// (block-sparse: constraint k depends on component k's parameters and on the global Lyapunov factor),
// quasi-Newton (limited-memory) Hessian.
#include "seds_internal.hpp"

#ifdef PBD_WITH_IPOPT

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include <cmath>
#include <mutex>
#include <string>
#include <vector>

namespace pbd::seds::detail {
namespace {

using Ipopt::Index;
using Ipopt::Number;

class SedsTnlp : public Ipopt::TNLP {
public:
  SedsTnlp(Tracker& t, const Eigen::VectorXd& x0) : t_(t), x0_(x0) {
    SedsProblem& p = t.problem();
    n_ = p.num_parameters();
    m_ = p.num_constraints();
    // Columns of constraint k: the parameters of component k and the global tail (Lyapunov Q).
    const int K = p.k();
    const int tail = p.mode() == StabilityMode::Lyapunov ? p.dim() * (p.dim() + 1) / 2 : 0;
    const int nc = (n_ - tail) / K;
    // Constraints are k-major: m_/K of them per component (1 for the eigenvalue form, d for the minors).
    const int per = m_ > 0 ? m_ / K : 1;
    for (int r = 0; r < m_; ++r) {
      const int k = r / per;
      for (int j = 0; j < nc; ++j) { rows_.push_back(r); cols_.push_back(k * nc + j); }
      for (int j = 0; j < tail; ++j) { rows_.push_back(r); cols_.push_back(n_ - tail + j); }
    }
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = n_;
    m = m_;
    nnz_jac_g = static_cast<Index>(rows_.size());
    nnz_h_lag = 0;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    for (Index i = 0; i < n; ++i) { xl[i] = -2e19; xu[i] = 2e19; }
    for (Index k = 0; k < m; ++k) { gl[k] = -2e19; gu[k] = 0.0; }
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    if (init_x) for (Index i = 0; i < n; ++i) x[i] = x0_[i];
    return true;
  }
  bool eval_f(Index n, const Number* x, bool new_x, Number& f) override {
    if (!ensure_f(n, x, new_x)) return false;
    f = fx_;
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* g) override {
    if (!ensure_f(n, x, new_x)) return false;
    for (Index i = 0; i < n; ++i) g[i] = grad_[i];
    return true;
  }
  bool eval_g(Index n, const Number* x, bool new_x, Index m, Number* g) override {
    if (!ensure_g(n, x, new_x)) return false;
    for (Index k = 0; k < m; ++k) g[k] = cval_[k];
    return true;
  }
  bool eval_jac_g(Index n, const Number* x, bool new_x, Index, Index nele, Index* iRow, Index* jCol,
                  Number* values) override {
    if (!values) {
      for (Index e = 0; e < nele; ++e) { iRow[e] = rows_[e]; jCol[e] = cols_[e]; }
      return true;
    }
    if (!ensure_g(n, x, new_x)) return false;
    for (Index e = 0; e < nele; ++e) values[e] = jac_(rows_[e], cols_[e]);
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number obj, Number inf_pr, Number, Number, Number,
                             Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    if (!t_.report(iter, obj, inf_pr)) return false;
    return !t_.stop();
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    xend_ = Eigen::Map<const Eigen::VectorXd>(x, n);
  }

  Eigen::VectorXd xend_;
  int iterations_ = 0;

private:
  bool same(const Eigen::VectorXd& cache, Index n, const Number* x) const {
    return cache.size() == n && std::equal(x, x + n, cache.data());
  }
  bool ensure_f(Index n, const Number* x, bool new_x) {
    if (!new_x && same(xf_, n, x)) return std::isfinite(fx_);
    xf_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    fx_ = t_.eval(Eigen::Map<const Eigen::VectorXd>(x, n), &grad_);
    return std::isfinite(fx_) && grad_.allFinite();
  }
  bool ensure_g(Index n, const Number* x, bool new_x) {
    if (!new_x && same(xg_, n, x)) return true;
    xg_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    t_.problem().constraints(xg_, cval_, &jac_);
    return cval_.allFinite() && jac_.allFinite();
  }

  Tracker& t_;
  Eigen::VectorXd x0_;
  int n_ = 0, m_ = 0;
  std::vector<Index> rows_, cols_;
  Eigen::VectorXd xf_, xg_, grad_, cval_;
  Eigen::MatrixXd jac_;
  double fx_ = 0;
};

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    default: return "error";
  }
}

}  // namespace

RunOutcome run_ipopt(Tracker& tracker, const Eigen::VectorXd& x0, int max_iterations) {
  const SedsOptions& o = tracker.options();
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  auto opts = app->Options();
  opts->SetIntegerValue("print_level", 0);
  opts->SetStringValue("sb", "yes");
  opts->SetStringValue("hessian_approximation", "limited-memory");
  opts->SetIntegerValue("max_iter", max_iterations);
  opts->SetNumericValue("tol", o.tolerance);
  opts->SetNumericValue("acceptable_tol", std::max(1e3 * o.tolerance, 1e-6));
  opts->SetNumericValue("constr_viol_tol", std::max(o.constraint_tolerance, 1e-12));
  opts->SetStringValue("mu_strategy", "monotone");
  // The start point is strictly feasible (diagonal negative A_k), so start with a small barrier parameter
  // rather than the default 0.1: with μ₀ = 0.1 the first hundred iterations stay at μ = 0.1 with 7–10
  // backtracking steps each and runs ended at the iteration cap far from the optimum or infeasible. The
  // scalar2 initial L-BFGS scaling gives full steps from the first iterations. Measured, 7×1000-point S
  // shape, likelihood K = 6: J −2.73 → −4.81 (Eigenvalue form), −3.67 → −4.83 (Minors) at the same cap.
  opts->SetNumericValue("mu_init", 1e-3);
  opts->SetStringValue("limited_memory_initialization", "scalar2");
  if (o.time_limit_s > 0) opts->SetNumericValue("max_cpu_time", std::max(1e-3, tracker.remaining_s()));
  RunOutcome out;
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    out.message = "ipopt: initialisation failed";
    out.x = x0;
    return out;
  }
  Ipopt::SmartPtr<SedsTnlp> nlp = new SedsTnlp(tracker, x0);
  Ipopt::ApplicationReturnStatus st;
  try {
    // Ipopt 3.11's MUMPS interface keeps global state: candidates trained in parallel (train_motion) run their
    // Ipopt solves one at a time.
    static std::mutex ipopt_mutex;
    const std::lock_guard<std::mutex> lock(ipopt_mutex);
    st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
  } catch (const std::exception& e) {
    out.message = std::string("ipopt: exception: ") + e.what();
    out.x = x0;
    return out;
  }
  out.iterations = nlp->iterations_;
  out.x = nlp->xend_.size() ? nlp->xend_ : x0;
  out.message = std::string("ipopt: ") + status_name(st);
  switch (st) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
    case Ipopt::Feasible_Point_Found:
      out.kind = RunOutcome::Converged;
      break;
    case Ipopt::Maximum_Iterations_Exceeded:
    case Ipopt::Maximum_CpuTime_Exceeded:
      out.kind = RunOutcome::Limit;
      break;
    case Ipopt::User_Requested_Stop:
      out.kind = RunOutcome::Stopped;
      break;
    case Ipopt::Search_Direction_Becomes_Too_Small:  // converged as far as the numerics allow
      out.kind = RunOutcome::Converged;
      break;
    default:
      out.kind = RunOutcome::Failed;
  }
  return out;
}

}  // namespace pbd::seds::detail

#endif  // PBD_WITH_IPOPT
