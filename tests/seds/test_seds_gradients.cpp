// Exact gradients of the SEDS costs and constraints against central finite differences, at random points.
#include "pbd/seds/ds.hpp"
#include "pbd/seds/gmm.hpp"
#include "pbd/seds/seds.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace {

using namespace pbd::seds;

TrainingSet random_data(int d, int T, std::mt19937_64& rng) {
  std::normal_distribution<double> N01;
  TrainingSet ts;
  ts.x.resize(d, T);
  ts.xd.resize(d, T);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < d; ++i) {
      ts.x(i, t) = 0.6 * N01(rng);
      ts.xd(i, t) = -0.8 * ts.x(i, t) + 0.3 * N01(rng);
    }
  ts.lengths = {T};
  ts.target = Eigen::VectorXd::Zero(d);
  return ts;
}

// A random point of θ around a plausible model (random GMM, then random perturbation of every entry).
Eigen::VectorXd random_theta(const SedsProblem& p, std::mt19937_64& rng) {
  const int d = p.dim(), K = p.k();
  std::normal_distribution<double> N01;
  std::uniform_real_distribution<double> U(0.2, 1.0);
  Gmm g;
  g.priors.resize(K);
  g.means.resize(2 * d, K);
  for (int k = 0; k < K; ++k) {
    g.priors[k] = U(rng);
    for (int i = 0; i < 2 * d; ++i) g.means(i, k) = 0.5 * N01(rng);
    Eigen::MatrixXd B(2 * d, 2 * d);
    for (int i = 0; i < 2 * d; ++i)
      for (int j = 0; j < 2 * d; ++j) B(i, j) = 0.3 * N01(rng);
    Eigen::MatrixXd S = B * B.transpose() + 0.1 * Eigen::MatrixXd::Identity(2 * d, 2 * d);
    g.covs.push_back(S);
  }
  g.priors /= g.priors.sum();
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(d, d);
  P(0, d - 1) += 0.2;
  P(d - 1, 0) += 0.2;
  Eigen::VectorXd th = p.pack(g, P);
  for (int i = 0; i < th.size(); ++i) th[i] += 0.05 * N01(rng);
  return th;
}

double rel_err(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).norm() / std::max(1e-12, std::max(a.norm(), b.norm()));
}

struct Case {
  Objective obj;
  StabilityMode mode;
  int d;
};

void check_jacobian(const SedsProblem& p, const Eigen::VectorXd& th, const Eigen::VectorXd& cv,
                    const Eigen::MatrixXd& J, const char* form, int trial);

class SedsGradient : public ::testing::TestWithParam<Case> {};

TEST_P(SedsGradient, CostMatchesCentralDifferences) {
  const Case c = GetParam();
  std::mt19937_64 rng(1000 + 10 * c.d + static_cast<int>(c.mode) + 5 * static_cast<int>(c.obj));
  const TrainingSet ts = random_data(c.d, 120, rng);
  SedsProblem p(ts, c.obj, c.mode, 3);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd th = random_theta(p, rng);
    Eigen::VectorXd g;
    const double J = p.evaluate(th, &g);
    ASSERT_TRUE(std::isfinite(J));
    EXPECT_NEAR(J, p.evaluate(th), 1e-12 * std::max(1.0, std::abs(J)));
    Eigen::VectorXd fd(th.size());
    for (int i = 0; i < th.size(); ++i) {
      const double h = 1e-6 * std::max(1.0, std::abs(th[i]));
      Eigen::VectorXd tp = th, tm = th;
      tp[i] += h;
      tm[i] -= h;
      fd[i] = (p.evaluate(tp) - p.evaluate(tm)) / (2 * h);
    }
    EXPECT_GT(g.norm(), 1e-6);
    EXPECT_LT(rel_err(g, fd), 1e-5) << "trial " << trial;
    // The priors (logits) on their own.
    Eigen::VectorXd gw(p.k()), fw(p.k());
    const int nc = (p.num_parameters() - (c.mode == StabilityMode::Lyapunov ? c.d * (c.d + 1) / 2 : 0)) / p.k();
    for (int k = 0; k < p.k(); ++k) {
      gw[k] = g[k * nc];
      fw[k] = fd[k * nc];
    }
    EXPECT_LT(rel_err(gw, fw), 1e-5) << "prior logits, trial " << trial;
  }
}

TEST_P(SedsGradient, ConstraintJacobianMatchesCentralDifferences) {
  const Case c = GetParam();
  std::mt19937_64 rng(2000 + 10 * c.d + static_cast<int>(c.mode) + 5 * static_cast<int>(c.obj));
  const TrainingSet ts = random_data(c.d, 30, rng);
  SedsProblem p(ts, c.obj, c.mode, 3);
  if (p.num_constraints() == 0) {
    // Parametrised: stable by construction at any θ.
    for (int trial = 0; trial < 5; ++trial) EXPECT_LT(p.stability_margin(random_theta(p, rng)), -1e-4 + 1e-12);
    return;
  }
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd th = random_theta(p, rng);
    Eigen::VectorXd cv;
    Eigen::MatrixXd J;
    p.constraints(th, cv, &J);
    ASSERT_EQ(cv.size(), p.k());
    check_jacobian(p, th, cv, J, "eigenvalue", trial);
  }
  // The smooth Sylvester form: d scaled leading minors per component, same Jacobian check.
  SedsProblem pm(ts, c.obj, c.mode, 3, 1e-4, 1e-6, ConstraintForm::Minors);
  ASSERT_EQ(pm.num_constraints(), 3 * c.d);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd th = random_theta(pm, rng);
    Eigen::VectorXd cv;
    Eigen::MatrixXd J;
    pm.constraints(th, cv, &J);
    ASSERT_EQ(cv.size(), 3 * c.d);
    check_jacobian(pm, th, cv, J, "minors", trial);
    // Sylvester: all scaled minors ≤ 0 ⇔ λ_max(B + δI) ≤ 0 (strictly: < 0 ⇔ < 0).
    EXPECT_EQ(cv.maxCoeff() < 0, pm.stability_margin(th) + 1e-4 < 0) << "trial " << trial;
  }
}

void check_jacobian(const SedsProblem& p, const Eigen::VectorXd& th, const Eigen::VectorXd& cv,
                    const Eigen::MatrixXd& J, const char* form, int trial) {
  {
    Eigen::MatrixXd fd(cv.size(), th.size());
    for (int i = 0; i < th.size(); ++i) {
      const double h = 1e-6 * std::max(1.0, std::abs(th[i]));
      Eigen::VectorXd tp = th, tm = th, cp, cm;
      tp[i] += h;
      tm[i] -= h;
      p.constraints(tp, cp);
      p.constraints(tm, cm);
      fd.col(i) = (cp - cm) / (2 * h);
    }
    for (int k = 0; k < cv.size(); ++k)
      EXPECT_LT(rel_err(J.row(k).transpose(), fd.row(k).transpose()), 1e-5)
          << form << " constraint " << k << " trial " << trial;
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllParametrisations, SedsGradient,
    ::testing::Values(Case{Objective::Likelihood, StabilityMode::Constraint, 2},
                      Case{Objective::Likelihood, StabilityMode::Constraint, 3},
                      Case{Objective::Likelihood, StabilityMode::Parametrised, 2},
                      Case{Objective::Likelihood, StabilityMode::Parametrised, 3},
                      Case{Objective::Likelihood, StabilityMode::Lyapunov, 2},
                      Case{Objective::Likelihood, StabilityMode::Lyapunov, 3},
                      Case{Objective::Mse, StabilityMode::Constraint, 2},
                      Case{Objective::Mse, StabilityMode::Constraint, 3},
                      Case{Objective::Mse, StabilityMode::Parametrised, 2},
                      Case{Objective::Mse, StabilityMode::Parametrised, 3},
                      Case{Objective::Mse, StabilityMode::Lyapunov, 2},
                      Case{Objective::Mse, StabilityMode::Lyapunov, 3},
                      // d = 2, 3 run the fused fixed-size passes; other d the GEMM form: both are checked
                      Case{Objective::Likelihood, StabilityMode::Constraint, 1},
                      Case{Objective::Likelihood, StabilityMode::Lyapunov, 4},
                      Case{Objective::Mse, StabilityMode::Constraint, 1},
                      Case{Objective::Mse, StabilityMode::Parametrised, 4}),
    [](const ::testing::TestParamInfo<Case>& i) {
      const char* o = i.param.obj == Objective::Likelihood ? "Likelihood" : "Mse";
      const char* m = i.param.mode == StabilityMode::Constraint     ? "Constraint"
                      : i.param.mode == StabilityMode::Parametrised ? "Parametrised"
                                                                    : "Lyapunov";
      return std::string(o) + m + "D" + std::to_string(i.param.d);
    });

TEST(SedsProblem, PackUnpackRoundTripKeepsTheModel) {
  std::mt19937_64 rng(7);
  const TrainingSet ts = random_data(2, 20, rng);
  for (auto obj : {Objective::Likelihood, Objective::Mse})
    for (auto mode : {StabilityMode::Constraint, StabilityMode::Lyapunov}) {
      SedsProblem p(ts, obj, mode, 2);
      const Eigen::VectorXd th = random_theta(p, rng);
      const Gmm g = p.to_joint(th);
      const Eigen::VectorXd th2 = p.pack(g, p.to_model(th).P);
      const DsModel a = p.to_model(th), b = p.to_model(th2);
      for (int k = 0; k < 2; ++k) {
        EXPECT_LT((a.A[k] - b.A[k]).norm(), 1e-6);
        EXPECT_LT((a.sigma[k] - b.sigma[k]).norm(), 1e-6);
        EXPECT_NEAR(a.priors[k], b.priors[k], 1e-12);
      }
      EXPECT_LT((a.P - b.P).norm(), 1e-6);
    }
}

TEST(SedsProblem, RejectsBadSetup) {
  TrainingSet ts;
  EXPECT_THROW(SedsProblem(ts, Objective::Mse, StabilityMode::Constraint, 2), Error);
  std::mt19937_64 rng(3);
  ts = random_data(2, 10, rng);
  EXPECT_THROW(SedsProblem(ts, Objective::Mse, StabilityMode::Constraint, 0), Error);
  SedsProblem p(ts, Objective::Mse, StabilityMode::Constraint, 2);
  Gmm wrong;
  wrong.priors = Eigen::VectorXd::Constant(2, 0.5);
  wrong.means = Eigen::MatrixXd::Zero(2, 2);  // dimension d instead of 2d
  wrong.covs = {Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(2, 2)};
  EXPECT_THROW(p.pack(wrong), Error);
}

}  // namespace

namespace {

using namespace pbd::seds;

// Where the cost is not finite, evaluate() must still write a defined gradient of the right size (zeros): NLopt
// copies num_parameters() values out of it, so a stale or unsized gradient would be read.
TEST(SedsProblem, NonFiniteCostWritesADefinedGradient) {
  std::mt19937_64 rng(5);
  const TrainingSet ts = random_data(2, 40, rng);
  for (auto obj : {Objective::Likelihood, Objective::Mse})
    for (auto mode : {StabilityMode::Constraint, StabilityMode::Parametrised, StabilityMode::Lyapunov}) {
      SedsProblem p(ts, obj, mode, 2);
      Eigen::VectorXd th = random_theta(p, rng);
      Eigen::VectorXd g;
      ASSERT_TRUE(std::isfinite(p.evaluate(th, &g)));
      // A log-diagonal entry of the first covariance factor so large that exp() overflows: Σ is not finite.
      th[1 + p.dim()] = 800.0;
      const std::vector<Eigen::VectorXd> stale_gradients = {Eigen::VectorXd(),
                                                            Eigen::VectorXd::Constant(p.num_parameters(), std::nan(""))};
      for (const Eigen::VectorXd& stale : stale_gradients) {
        g = stale;
        const double J = p.evaluate(th, &g);
        EXPECT_TRUE(std::isinf(J) && J > 0) << J;
        ASSERT_EQ(g.size(), p.num_parameters()) << "objective " << static_cast<int>(obj) << " mode " << static_cast<int>(mode);
        EXPECT_TRUE(g.allFinite());
        EXPECT_EQ(g.cwiseAbs().maxCoeff(), 0.0);
      }
    }
}

}  // namespace

namespace {

using namespace pbd::seds;

// project_feasible makes any θ stable by changing the A_k only, and leaves a stable A_k alone.
TEST(SedsProblem, ProjectFeasibleClampsOnlyTheUnstableComponents) {
  std::mt19937_64 rng(9);
  const TrainingSet ts = random_data(2, 40, rng);
  for (auto obj : {Objective::Likelihood, Objective::Mse})
    for (auto mode : {StabilityMode::Constraint, StabilityMode::Lyapunov}) {
      SedsProblem p(ts, obj, mode, 3);
      int unstable_seen = 0;
      for (int trial = 0; trial < 4; ++trial) {
        const Eigen::VectorXd th = random_theta(p, rng);
        const DsModel before = p.to_model(th);
        const Eigen::VectorXd pr = p.project_feasible(th);
        const DsModel after = p.to_model(pr);
        EXPECT_LE(p.stability_margin(pr), -1e-4 * (1 - 1e-6)) << "objective " << static_cast<int>(obj) << " mode "
                                                                << static_cast<int>(mode);
        EXPECT_LT((after.P - before.P).norm(), 1e-9);
        for (int k = 0; k < 3; ++k) {
          EXPECT_LT((after.mu.col(k) - before.mu.col(k)).norm(), 1e-9);
          EXPECT_LT((after.sigma[k] - before.sigma[k]).norm(), 1e-6 * (1 + before.sigma[k].norm()));
          DsModel one = before;  // component k alone: was it stable?
          one.A = {before.A[k]};
          one.mu = before.mu.col(k);
          one.sigma = {before.sigma[k]};
          one.priors = Eigen::VectorXd::Ones(1);
          if (stability_margin(one) <= -1e-4) {
            EXPECT_LT((after.A[k] - before.A[k]).norm(), 1e-6 * (1 + before.A[k].norm())) << "stable A_k changed";
          } else {
            ++unstable_seen;
          }
        }
      }
      EXPECT_GT(unstable_seen, 0);  // the random points do exercise the clamping
    }
}

}  // namespace

namespace {

using namespace pbd::seds;

// Components far apart (most points have weights below e⁻⁴⁰ of their largest for all but one component: the passes
// for d = 2, 3 skip those): the cost must still equal the mixture's own figures computed independently — the
// likelihood from gmm.hpp's log-sum-exp density of to_joint(θ), the MSE from the evaluator's learned field of
// to_model(θ) — and the gradient its central differences.
TEST(SedsProblem, SeparatedComponentsCostMatchesTheMixtureAndGradientDifferences) {
  for (int d : {2, 3}) {
    std::mt19937_64 rng(40 + d);
    std::normal_distribution<double> N01;
    const int K = 3, per = 50, bridge = 40;  // per cluster: points around its centre, points on the way to the next
    Eigen::MatrixXd centres = Eigen::MatrixXd::Zero(d, K);
    centres(0, 0) = 2.0;
    centres(1, 1) = 2.0;
    centres(0, 2) = -2.0;
    TrainingSet ts;
    const int T = K * (per + bridge);
    ts.x.resize(d, T);
    ts.xd.resize(d, T);
    for (int k = 0; k < K; ++k)
      for (int j = 0; j < per + bridge; ++j) {
        const int t = k * (per + bridge) + j;
        // on the bridge the other component's weight runs through every size, from ~1 to far below e⁻⁴⁰
        const double u = j < per ? 0.0 : (j - per + 0.5) / bridge;
        ts.x.col(t) = (1 - u) * centres.col(k) + u * centres.col((k + 1) % K);
        for (int i = 0; i < d; ++i) ts.x(i, t) += 0.08 * N01(rng);
        ts.xd.col(t) = -0.7 * ts.x.col(t);
        for (int i = 0; i < d; ++i) ts.xd(i, t) += 0.05 * N01(rng);
      }
    ts.lengths = {T};
    ts.target = Eigen::VectorXd::Zero(d);
    Gmm g;
    g.priors = Eigen::VectorXd::Constant(K, 1.0 / K);
    g.means.resize(2 * d, K);
    for (int k = 0; k < K; ++k) {
      g.means.col(k).head(d) = centres.col(k);
      g.means.col(k).tail(d) = -0.7 * centres.col(k);
      Eigen::MatrixXd S = Eigen::MatrixXd::Identity(2 * d, 2 * d) * 0.01;
      S.bottomLeftCorner(d, d) = -0.007 * Eigen::MatrixXd::Identity(d, d);
      S.topRightCorner(d, d) = S.bottomLeftCorner(d, d);
      g.covs.push_back(S);
    }
    Eigen::MatrixXd Z(2 * d, ts.size());
    Z.topRows(d) = ts.x;
    Z.bottomRows(d) = ts.xd;
    for (auto obj : {Objective::Likelihood, Objective::Mse})
      for (auto mode : {StabilityMode::Constraint, StabilityMode::Parametrised}) {
        SedsProblem p(ts, obj, mode, K);
        Eigen::VectorXd th = p.pack(g);
        for (int i = 0; i < th.size(); ++i) th[i] += 0.02 * N01(rng);
        // The case under test: some point's weight for some component is below e⁻⁴⁰ of its largest.
        const Gmm joint = p.to_joint(th);
        const Eigen::MatrixXd R = responsibilities(joint, Z);
        ASSERT_LT(R.minCoeff(), 1e-30) << "d " << d;
        // ... and some point's second weight lies between e⁻⁴⁰ and 1e-3 of its largest (what a cut that were too
        // coarse would drop)
        int between = 0;
        for (int t = 0; t < R.cols(); ++t) {
          Eigen::VectorXd r = R.col(t);
          std::sort(r.data(), r.data() + r.size());
          const double ratio = r[r.size() - 2] / r[r.size() - 1];
          between += ratio > 1e-17 && ratio < 1e-3;
        }
        ASSERT_GT(between, 0) << "d " << d;
        Eigen::VectorXd grad;
        const double J = p.evaluate(th, &grad);
        double ref = 0.0;
        if (obj == Objective::Likelihood) {
          ref = -log_likelihood(joint, Z) / ts.size();
        } else {
          const DsEvaluator ev(p.to_model(th));
          Eigen::VectorXd f(d);
          for (int t = 0; t < ts.size(); ++t) {
            ev.velocity_normalised(ts.x.col(t), f);
            ref += 0.5 * (f - ts.xd.col(t)).squaredNorm();
          }
          ref /= ts.size();
        }
        EXPECT_NEAR(J, ref, 1e-10 * std::max(1.0, std::abs(ref))) << "d " << d << " objective " << static_cast<int>(obj);
        Eigen::VectorXd fd(th.size());
        for (int i = 0; i < th.size(); ++i) {
          const double h = 1e-6 * std::max(1.0, std::abs(th[i]));
          Eigen::VectorXd tp = th, tm = th;
          tp[i] += h;
          tm[i] -= h;
          fd[i] = (p.evaluate(tp) - p.evaluate(tm)) / (2 * h);
        }
        EXPECT_GT(grad.norm(), 1e-6);
        EXPECT_LT(rel_err(grad, fd), 1e-5) << "d " << d << " objective " << static_cast<int>(obj) << " mode "
                                           << static_cast<int>(mode);
      }
  }
}

}  // namespace
