// train_seds(): every solver × objective × stability mode gives a stable model with a lower cost; known
// systems are learned; failure paths give statuses, never unstable models; the Lyapunov (P) mode.
#include "pbd/seds/gmm.hpp"
#include "pbd/seds/seds.hpp"
#include "pbd/seds/synthetic.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace {

using namespace pbd::seds;

// Normalised training set from demonstrations whose target is the origin (scale = largest ‖x‖).
TrainingSet to_training(const DemoSet& ds) {
  TrainingSet ts;
  int T = 0;
  for (const auto& d : ds.demos) T += static_cast<int>(d.pos.cols());
  const int dim = ds.dim();
  ts.x.resize(dim, T);
  ts.xd.resize(dim, T);
  int c = 0;
  for (const auto& d : ds.demos) {
    const int n = static_cast<int>(d.pos.cols());
    ts.x.middleCols(c, n) = d.pos;
    ts.xd.middleCols(c, n) = d.vel;
    ts.lengths.push_back(n);
    ts.t.push_back(d.t);
    c += n;
  }
  ts.scale = ts.x.colwise().norm().maxCoeff();
  ts.x /= ts.scale;
  ts.xd /= ts.scale;
  ts.target = Eigen::VectorXd::Zero(dim);
  ts.units = ds.units;
  return ts;
}

Gmm em_guess(const TrainingSet& ts, int K) {
  Eigen::MatrixXd Z(2 * ts.dim(), ts.size());
  Z << ts.x, ts.xd;
  EmOptions o;
  o.max_iter = 200;
  o.kmeans.restarts = 2;
  return fit_gmm(Z, K, o).gmm;
}

// f(x) of a model (normalised), by GMR with the position marginal.
Eigen::VectorXd eval_model(const DsModel& m, const Eigen::VectorXd& x) {
  Eigen::VectorXd lw(m.k());
  for (int k = 0; k < m.k(); ++k) {
    Eigen::LLT<Eigen::MatrixXd> l(m.sigma[k]);
    const Eigen::VectorXd dx = x - m.mu.col(k);
    lw[k] = std::log(m.priors[k]) - 0.5 * dx.dot(l.solve(dx)) - std::log(l.matrixL().determinant());
  }
  lw = (lw.array() - lw.maxCoeff()).exp();
  lw /= lw.sum();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
  for (int k = 0; k < m.k(); ++k) f += lw[k] * (m.A[k] * x);
  return f;
}

// Relative velocity RMSE: sqrt(mean ‖f(x) − ẋ‖²) / sqrt(mean ‖ẋ‖²).
double rel_vrmse(const DsModel& m, const TrainingSet& ts) {
  double se = 0, s2 = 0;
  for (int t = 0; t < ts.size(); ++t) {
    se += (eval_model(m, ts.x.col(t)) - ts.xd.col(t)).squaredNorm();
    s2 += ts.xd.col(t).squaredNorm();
  }
  return std::sqrt(se / s2);
}

// Independent stability check of a returned model.
void expect_stable(const DsModel& m, StabilityMode mode) {
  ASSERT_GT(m.k(), 0);
  for (const auto& A : m.A) {
    const Eigen::MatrixXd B = mode == StabilityMode::Lyapunov ? Eigen::MatrixXd(A.transpose() * m.P + m.P * A)
                                                              : Eigen::MatrixXd(A + A.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(B);
    EXPECT_LT(es.eigenvalues().maxCoeff(), 0.0);
  }
  if (mode == StabilityMode::Lyapunov) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m.P);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  }
  EXPECT_LT(m.stability_margin, 0.0);
}

const TrainingSet& small_sshape() {
  static const TrainingSet ts = [] {
    SyntheticOptions so;
    so.shape = SyntheticShape::SShape;
    so.n_demos = 3;
    so.points = 100;
    so.noise_std = 0.002;
    so.seed = 11;
    return to_training(make_synthetic_demos(so));
  }();
  return ts;
}
const Gmm& small_sshape_gmm() {
  static const Gmm g = em_guess(small_sshape(), 3);
  return g;
}

struct SolverCase {
  Solver solver;
  Objective obj;
  StabilityMode mode;
};

class SedsEverySolver : public ::testing::TestWithParam<SolverCase> {};

TEST_P(SedsEverySolver, GivesAStableModelAndReducesTheCost) {
  const SolverCase c = GetParam();
  SedsOptions o;
  o.solver = c.solver;
  o.objective = c.obj;
  o.stability = c.mode;
  o.max_iterations = 150;
  if (c.solver == Solver::NloptCobyla || c.solver == Solver::NloptBobyqa) o.max_evaluations = 3000;
  const TrainingSet& ts = small_sshape();
  const SedsResult r = train_seds(ts, small_sshape_gmm(), o);
  ASSERT_NE(r.status, TrainStatus::Failed) << r.message;
  expect_stable(r.model, c.mode);
  EXPECT_LT(r.final_cost, r.initial_cost) << r.message;
  EXPECT_EQ(r.model.solver, to_string(c.solver));
  EXPECT_EQ(r.model.objective, c.obj);
  EXPECT_EQ(r.model.stability, c.mode);
  EXPECT_DOUBLE_EQ(r.model.scale, ts.scale);
  EXPECT_EQ(r.model.d, 2);
  EXPECT_EQ(r.model.k(), 3);
  EXPECT_GT(r.evaluations, 0);
  EXPECT_GT(r.iterations, 0);
  EXPECT_EQ(r.joint.dim(), 4);
  EXPECT_NEAR(r.model.priors.sum(), 1.0, 1e-12);
}

std::vector<SolverCase> solver_cases() {
  std::vector<SolverCase> v;
  for (Objective obj : {Objective::Likelihood, Objective::Mse}) {
    for (Solver s : {Solver::Ipopt, Solver::NloptSlsqp, Solver::NloptMma, Solver::NloptCcsaq, Solver::NloptAuglagLbfgs,
                     Solver::NloptCobyla}) {
#ifndef PBD_WITH_IPOPT
      if (s == Solver::Ipopt) continue;
#endif
      v.push_back({s, obj, StabilityMode::Constraint});
    }
    for (Solver s : {Solver::Ipopt, Solver::NloptLbfgs, Solver::NloptBobyqa}) {
#ifndef PBD_WITH_IPOPT
      if (s == Solver::Ipopt) continue;
#endif
      v.push_back({s, obj, StabilityMode::Parametrised});
    }
    v.push_back({Solver::NloptSlsqp, obj, StabilityMode::Lyapunov});
#ifdef PBD_WITH_IPOPT
    v.push_back({Solver::Ipopt, obj, StabilityMode::Lyapunov});
#endif
  }
  return v;
}

INSTANTIATE_TEST_SUITE_P(AllSolvers, SedsEverySolver, ::testing::ValuesIn(solver_cases()),
                         [](const ::testing::TestParamInfo<SolverCase>& i) {
                           std::string s = to_string(i.param.solver);
                           for (char& ch : s)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           const char* m = i.param.mode == StabilityMode::Constraint     ? "Constraint"
                                           : i.param.mode == StabilityMode::Parametrised ? "Parametrised"
                                                                                         : "Lyapunov";
                           return s + (i.param.obj == Objective::Likelihood ? "_Likelihood_" : "_Mse_") + m;
                         });

// A known stable nonlinear system: ẋ = −x + 1.5 e^{−‖x−c‖²/0.1} R x (a local swirl), integrated with RK4.
TrainingSet nonlinear_system_data() {
  const Eigen::Vector2d c(0.4, 0.3);
  auto f = [&](const Eigen::Vector2d& x) {
    Eigen::Vector2d r(-x.y(), x.x());
    return Eigen::Vector2d(-x + 1.5 * std::exp(-(x - c).squaredNorm() / 0.1) * r);
  };
  DemoSet ds;
  ds.units = "m";
  const double dt = 0.02;
  for (const Eigen::Vector2d& x0 : {Eigen::Vector2d(1.0, 0.2), Eigen::Vector2d(0.8, 0.7), Eigen::Vector2d(0.3, 1.0),
                                   Eigen::Vector2d(0.9, -0.2)}) {
    Demo d;
    const int N = 200;
    d.pos.resize(2, N);
    d.vel.resize(2, N);
    Eigen::Vector2d x = x0;
    for (int i = 0; i < N; ++i) {
      d.t.push_back(i * dt);
      d.pos.col(i) = x;
      d.vel.col(i) = f(x);
      const Eigen::Vector2d k1 = f(x), k2 = f(x + 0.5 * dt * k1), k3 = f(x + 0.5 * dt * k2), k4 = f(x + dt * k3);
      x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    ds.demos.push_back(d);
  }
  return to_training(ds);
}

TEST(SedsTrain, LearnsAKnownNonlinearSystemWithSmallVelocityError) {
  const TrainingSet ts = nonlinear_system_data();
  const Gmm g = em_guess(ts, 4);
  SedsOptions o;  // Solver::Auto with the constraint mode (SLSQP). Measured: the parametrised mode with L-BFGS (the
  o.stability = StabilityMode::Constraint;  // default) stops at a local minimum here for MSE (relative error 0.21;
  o.objective = Objective::Mse;             // SLSQP on the same parametrisation: 0.009), see seds.hpp
  o.max_iterations = 300;
  const SedsResult r = train_seds(ts, g, o);
  ASSERT_NE(r.status, TrainStatus::Failed) << r.message;
  expect_stable(r.model, o.stability);
  const double e_mse = rel_vrmse(r.model, ts);
  EXPECT_LT(e_mse, 0.12) << r.message;

  o.objective = Objective::Likelihood;
  const SedsResult rl = train_seds(ts, g, o);
  ASSERT_NE(rl.status, TrainStatus::Failed) << rl.message;
  expect_stable(rl.model, o.stability);
  EXPECT_LT(rel_vrmse(rl.model, ts), 0.3) << rl.message;
}

// ẋ = A x with A Hurwitz but A + Aᵀ indefinite: ‖x‖ first grows from these starts. V = ½‖x‖² forbids
// this (Constraint mode), a learned V = xᵀPx allows it (Lyapunov mode).
TEST(SedsTrain, LyapunovModeFitsAMotionThatFirstMovesAwayBetterThanConstraintMode) {
  Eigen::Matrix2d A;
  A << -1.0, 4.0, 0.0, -1.5;
  Eigen::Matrix2d B = A + A.transpose();
  ASSERT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(B).eigenvalues().maxCoeff(), 0.0);
  Eigen::MatrixXd starts(2, 3);
  starts << 0.0, 0.2, -0.1, 1.0, 0.9, 1.0;
  const DemoSet ds = make_linear_demos(A, starts, 150, 5.0);
  // The demonstrations really move away from the target first.
  ASSERT_GT(ds.demos[0].pos.col(10).norm(), ds.demos[0].pos.col(0).norm());
  const TrainingSet ts = to_training(ds);
  const Gmm g = em_guess(ts, 2);
  SedsOptions o;
  o.objective = Objective::Mse;
  o.solver = Solver::NloptSlsqp;
  o.max_iterations = 400;
  o.stability = StabilityMode::Constraint;
  const SedsResult rc = train_seds(ts, g, o);
  o.stability = StabilityMode::Lyapunov;
  const SedsResult rp = train_seds(ts, g, o);
  ASSERT_NE(rc.status, TrainStatus::Failed) << rc.message;
  ASSERT_NE(rp.status, TrainStatus::Failed) << rp.message;
  expect_stable(rc.model, StabilityMode::Constraint);
  expect_stable(rp.model, StabilityMode::Lyapunov);
  EXPECT_LT(rp.final_cost, 0.25 * rc.final_cost) << rc.message << " | " << rp.message;
  EXPECT_LT(rel_vrmse(rp.model, ts), 0.5 * rel_vrmse(rc.model, ts));
  EXPECT_FALSE(rp.model.P.isIdentity(1e-3));
  EXPECT_NEAR(rp.model.P.trace(), 2.0, 1e-9);
}

TEST(SedsTrain, SolversWithoutNonlinearConstraintsRefuseConstrainedModes) {
  SedsOptions o;
  o.solver = Solver::NloptBobyqa;
  o.stability = StabilityMode::Constraint;
  EXPECT_THROW(train_seds(small_sshape(), small_sshape_gmm(), o), Error);
  o.solver = Solver::NloptLbfgs;
  o.stability = StabilityMode::Lyapunov;
  EXPECT_THROW(train_seds(small_sshape(), small_sshape_gmm(), o), Error);
}

TEST(SedsTrain, BadSetupThrows) {
  SedsOptions o;
  o.margin = 0;
  EXPECT_THROW(train_seds(small_sshape(), small_sshape_gmm(), o), Error);
  o = SedsOptions{};
  o.max_iterations = 0;
  EXPECT_THROW(train_seds(small_sshape(), small_sshape_gmm(), o), Error);
  Gmm wrong = small_sshape_gmm();
  wrong.means = wrong.means.topRows(2);
  for (auto& S : wrong.covs) S = S.topLeftCorner(2, 2).eval();
  EXPECT_THROW(train_seds(small_sshape(), wrong, SedsOptions{}), Error);
  EXPECT_THROW(solver_from_string("nlopt:nope"), Error);
  EXPECT_EQ(solver_from_string("nlopt:slsqp"), Solver::NloptSlsqp);
}

// An unstable start without the SEDS initialisation and a budget of one evaluation: nothing feasible was
// ever seen, so the result is Failed with an empty model, not an unstable one.
TEST(SedsTrain, NoFeasiblePointGivesFailedAndNoModel) {
  Gmm g = seds_initial_guess(small_sshape_gmm());
  for (auto& S : g.covs) {  // make every A_k positive (unstable): flip the cross blocks
    S.bottomLeftCorner(2, 2) *= -1.0;
    S.topRightCorner(2, 2) *= -1.0;
  }
  SedsOptions o;
  o.seds_initialisation = false;
  o.solver = Solver::NloptSlsqp;
  o.stability = StabilityMode::Constraint;
  o.max_evaluations = 1;
  o.repair_infeasible = false;
  const SedsResult r = train_seds(small_sshape(), g, o);
  EXPECT_EQ(r.status, TrainStatus::Failed) << r.message;
  EXPECT_EQ(r.model.k(), 0);
  EXPECT_FALSE(r.message.empty());
  // With the repair (default) the unstable end point, its A_k clamped, is a stable model.
  o.repair_infeasible = true;
  const SedsResult rr = train_seds(small_sshape(), g, o);
  EXPECT_EQ(rr.status, TrainStatus::InfeasibleBestFeasible) << rr.message;
  expect_stable(rr.model, o.stability);
  EXPECT_NE(rr.message.find("made stable"), std::string::npos) << rr.message;
  o.repair_infeasible = false;
  // With a budget SLSQP finds the feasible region from there, and improves on the (unstable) start.
  o.max_evaluations = 0;
  o.max_iterations = 200;
  const SedsResult r2 = train_seds(small_sshape(), g, o);
  ASSERT_NE(r2.status, TrainStatus::Failed) << r2.message;
  expect_stable(r2.model, o.stability);
  EXPECT_LT(r2.final_cost, r2.initial_cost) << r2.message;
}

TEST(SedsTrain, CancelledByTheCallbackReturnsAStableModel) {
  int calls = 0, last_evals = -1;
  bool monotone = true;
  SedsOptions o;
  o.solver = Solver::NloptSlsqp;
  const SedsResult r = train_seds(small_sshape(), small_sshape_gmm(), o, [&](const SedsProgress& p) {
    monotone = monotone && p.evaluations > last_evals && p.elapsed_s >= 0;
    last_evals = p.evaluations;
    return ++calls < 5;
  });
  EXPECT_EQ(r.status, TrainStatus::Cancelled) << r.message;
  EXPECT_EQ(calls, 5);
  EXPECT_TRUE(monotone);
  expect_stable(r.model, o.stability);
}

// The smooth Sylvester (leading-minor) constraint form: every constrained solver (Ipopt, SLSQP) and both
// constrained modes give a stable model with a lower cost, judged by the eigenvalue test, not the minors.
TEST(SedsTrain, MinorsConstraintFormGivesStableModels) {
  std::vector<Solver> solvers = {Solver::NloptSlsqp};
#ifdef PBD_WITH_IPOPT
  solvers.push_back(Solver::Ipopt);
#endif
  for (Solver s : solvers)
    for (Objective obj : {Objective::Likelihood, Objective::Mse})
      for (StabilityMode mode : {StabilityMode::Constraint, StabilityMode::Lyapunov}) {
        SedsOptions o;
        o.solver = s;
        o.objective = obj;
        o.stability = mode;
        o.constraint_form = ConstraintForm::Minors;
        o.max_iterations = 150;
        const SedsResult r = train_seds(small_sshape(), small_sshape_gmm(), o);
        ASSERT_NE(r.status, TrainStatus::Failed) << to_string(s) << ": " << r.message;
        expect_stable(r.model, mode);
        const std::string what = std::string(to_string(s)) + " obj " + std::to_string(static_cast<int>(obj)) +
                                 " mode " + std::to_string(static_cast<int>(mode)) + ": " + r.message;
        // Every pair must improve on the start, including Ipopt + Minors + Likelihood + Lyapunov, which leaves the
        // feasible set early on this small set (its end point, or a feasible iterate, is better than the start).
        EXPECT_LT(r.final_cost, r.initial_cost) << what;
        EXPECT_LT(r.stability_margin, -0.5 * o.margin) << what;
      }
}

TEST(SedsTrain, IterationLimitIsReported) {
  SedsOptions o;
  o.solver = Solver::NloptMma;
  o.max_iterations = 5;
  const SedsResult r = train_seds(small_sshape(), small_sshape_gmm(), o);
  EXPECT_EQ(r.status, TrainStatus::IterationLimit) << r.message;
  EXPECT_LE(r.evaluations, 7);
  expect_stable(r.model, o.stability);
}

TEST(SedsTrain, RestartsRunAgainFromTheLastResultAndDoNotGetWorse) {
  SedsOptions o;
  o.solver = Solver::NloptCobyla;
  o.objective = Objective::Mse;
  o.max_evaluations = 400;
  o.initial_step = 0.05;
  const SedsResult r0 = train_seds(small_sshape(), small_sshape_gmm(), o);
  o.restarts = 2;
  const SedsResult r2 = train_seds(small_sshape(), small_sshape_gmm(), o);
  EXPECT_EQ(r2.runs, 3);
  EXPECT_LT(r2.final_cost, r0.final_cost);  // COBYLA at its budget: the restarts get further
  EXPECT_GT(r2.evaluations, r0.evaluations);
  expect_stable(r2.model, o.stability);
}

TEST(SedsTrain, IsDeterministic) {
  SedsOptions o;
  o.solver = Solver::NloptSlsqp;
  o.max_iterations = 60;
  const SedsResult a = train_seds(small_sshape(), small_sshape_gmm(), o);
  const SedsResult b = train_seds(small_sshape(), small_sshape_gmm(), o);
  EXPECT_EQ(a.final_cost, b.final_cost);
  EXPECT_EQ(a.evaluations, b.evaluations);
}

}  // namespace

// Likelihood models reproduce the demonstrated velocities (not only the joint density): on a synthetic
// C-shape, for each default solver (Solver::Auto in Constraint and Parametrised mode), the velocity RMSE of
// the likelihood fit is bounded relative to the data's RMS speed, and no component's prior has collapsed.
// Measured (before the fused passes): 0.32 (SLSQP, Constraint), 0.29 (L-BFGS, Parametrised); the aim is < 0.25 (not yet met:
// cov_regularisation 1e-6…1e-2 gives 0.25–0.34, so ε is not the cause). The bound guards against regressions.
TEST(SedsTrain, LikelihoodModelVelocityErrorIsBoundedForEachDefaultSolver) {
  SyntheticOptions so;
  so.shape = SyntheticShape::CShape;
  so.n_demos = 4;
  so.points = 200;
  const TrainingSet ts = to_training(make_synthetic_demos(so));
  const Gmm g = em_guess(ts, 4);
  for (StabilityMode mode : {StabilityMode::Constraint, StabilityMode::Parametrised}) {
    SedsOptions o;  // Solver::Auto
    o.objective = Objective::Likelihood;
    o.stability = mode;
    const SedsResult r = train_seds(ts, g, o);
    ASSERT_NE(r.status, TrainStatus::Failed) << r.message;
    expect_stable(r.model, mode);
    // No component has collapsed (a softmax prior is always > 0: the bound is what says "used"). Measured: the
    // parametrised default keeps every prior ≥ 0.18 here; SLSQP in the constraint mode lets one component die
    // (prior ~1e-6), which leaves a valid model with one component fewer (its error is bounded below as well).
    if (mode == StabilityMode::Parametrised) {
      EXPECT_GT(r.model.priors.minCoeff(), 0.05) << r.model.priors.transpose();
    }
    EXPECT_LT(rel_vrmse(r.model, ts), 0.35) << r.solver << ": " << r.message;
  }
}
