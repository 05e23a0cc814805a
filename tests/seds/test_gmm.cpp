// Tests of k-means, EM, BIC, GMR and the SEDS initial point.
#include "pbd/seds/ds.hpp"
#include "pbd/seds/gmm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace pbd::seds;

namespace {

// N points from a known 2-D mixture of 3 well separated Gaussians.
Eigen::MatrixXd three_blobs(int per, std::uint64_t seed, std::vector<int>* truth = nullptr, double spread = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const double cx[3] = {0.0, 10.0, 0.0}, cy[3] = {0.0, 0.0, 10.0}, sd[3] = {1.0, 0.5, 2.0};
  Eigen::MatrixXd X(2, 3 * per);
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < per; ++i) {
      X(0, c * per + i) = cx[c] + spread * sd[c] * n(rng);
      X(1, c * per + i) = cy[c] + spread * sd[c] * n(rng);
      if (truth) truth->push_back(c);
    }
  return X;
}

}  // namespace

TEST(Kmeans, FindsSeparatedClustersDeterministically) {
  std::vector<int> truth;
  const Eigen::MatrixXd X = three_blobs(100, 3, &truth, 0.5);
  const KmeansResult a = kmeans(X, 3, {});
  const KmeansResult b = kmeans(X, 3, {});
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.centers, b.centers);
  // each true cluster maps to one label
  for (int c = 0; c < 3; ++c)
    for (int i = 1; i < 100; ++i) EXPECT_EQ(a.labels[c * 100 + i], a.labels[c * 100]);
  EXPECT_NE(a.labels[0], a.labels[100]);
  EXPECT_NE(a.labels[0], a.labels[200]);
  EXPECT_NE(a.labels[100], a.labels[200]);
}

TEST(Kmeans, TooFewDistinctPointsThrows) {
  Eigen::MatrixXd X(2, 10);
  X.setZero();
  X.col(3) << 1, 1;
  EXPECT_THROW(kmeans(X, 3, {}), Error);
  EXPECT_NO_THROW(kmeans(X, 2, {}));
  Eigen::MatrixXd Y = X;
  Y(0, 0) = std::nan("");
  EXPECT_THROW(kmeans(Y, 2, {}), Error);
}

TEST(Em, RecoversKnownMixture) {
  const Eigen::MatrixXd X = three_blobs(400, 5);
  const EmResult r = fit_gmm(X, 3, {});
  EXPECT_TRUE(r.converged);
  validate(r.gmm);
  // match components by mean
  const double cx[3] = {0.0, 10.0, 0.0}, cy[3] = {0.0, 0.0, 10.0}, sd[3] = {1.0, 0.5, 2.0};
  for (int c = 0; c < 3; ++c) {
    int best = 0;
    double bd = 1e9;
    for (int k = 0; k < 3; ++k) {
      const double dd = std::hypot(r.gmm.means(0, k) - cx[c], r.gmm.means(1, k) - cy[c]);
      if (dd < bd) { bd = dd; best = k; }
    }
    EXPECT_LT(bd, 0.3);
    EXPECT_NEAR(r.gmm.priors(best), 1.0 / 3.0, 0.02);
    EXPECT_NEAR(std::sqrt(r.gmm.covs[best](0, 0)), sd[c], 0.15 * sd[c]);
  }
  EXPECT_NEAR(r.log_likelihood, log_likelihood(r.gmm, X), 1e-6 * std::abs(r.log_likelihood));
  // determinism
  const EmResult r2 = fit_gmm(X, 3, {});
  EXPECT_EQ(r.gmm.means, r2.gmm.means);
}

TEST(Em, SingleGaussianIsSampleMeanAndCovariance) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd X(3, 500);
  for (int j = 0; j < 500; ++j) X.col(j) << n(rng), 2 * n(rng) + 1, n(rng) - 3;
  EmOptions o;
  o.reg_covar = 0.0;
  const EmResult r = fit_gmm(X, 1, o);
  const Eigen::VectorXd mu = X.rowwise().mean();
  const Eigen::MatrixXd C = (X.colwise() - mu) * (X.colwise() - mu).transpose() / 500.0;
  EXPECT_LT((r.gmm.means.col(0) - mu).norm(), 1e-12);
  EXPECT_LT((r.gmm.covs[0] - C).norm(), 1e-10);
  // log-likelihood of a Gaussian at the MLE: −N/2 (D log 2π + log det C + D)
  const double expect = -250.0 * (3 * std::log(2 * M_PI) + std::log(C.determinant()) + 3);
  EXPECT_NEAR(r.log_likelihood, expect, 1e-8 * std::abs(expect));
}

TEST(Em, DegenerateDataNeverNaN) {
  // points on a line in 3-D (singular covariance) plus duplicates
  Eigen::MatrixXd X(3, 120);
  for (int j = 0; j < 120; ++j) X.col(j) << (j % 40) * 0.1, 2.0 * (j % 40) * 0.1, 5.0;
  const EmResult r = fit_gmm(X, 4, {});
  EXPECT_TRUE(std::isfinite(r.log_likelihood));
  for (const auto& S : r.gmm.covs) {
    EXPECT_TRUE(S.allFinite());
    EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(S).info(), Eigen::Success);
  }
  EXPECT_TRUE(r.gmm.priors.allFinite());
  // far away points: finite log pdf
  Eigen::MatrixXd far(3, 1);
  far << 1e6, -1e6, 1e6;
  EXPECT_TRUE(std::isfinite(log_pdf(r.gmm, far)(0)));
}

TEST(Em, KTooLargeThrowsClearly) {
  const Eigen::MatrixXd X = three_blobs(5, 1);  // 15 points, D = 2 → K ≤ 5
  EXPECT_NO_THROW(fit_gmm(X, 5, {}));
  try {
    fit_gmm(X, 6, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("K = 6"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("18"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit_gmm(X, 0, {}), Error);
  EXPECT_THROW(select_k(X, 1, 8, {}), Error);
  EXPECT_THROW(select_k(X, 3, 2, {}), Error);
}

TEST(Bic, FormulaAndSelectsTrueK) {
  EXPECT_EQ(gmm_free_parameters(1, 2), 0 + 2 + 3);
  EXPECT_EQ(gmm_free_parameters(6, 4), 5 + 24 + 60);
  EXPECT_DOUBLE_EQ(bic(-100.0, 10, 100), 100.0 + 5.0 * std::log(100.0));
  const Eigen::MatrixXd X = three_blobs(150, 7);
  const BicTable t = select_k(X, 1, 6, {});
  ASSERT_EQ(t.rows.size(), 6u);
  EXPECT_EQ(t.best_k, 3);
  for (const BicRow& r : t.rows) {
    EXPECT_EQ(r.n_params, gmm_free_parameters(r.k, 2));
    EXPECT_DOUBLE_EQ(r.bic, bic(r.log_likelihood, r.n_params, 450));
  }
  const BicTable t2 = select_k(X, 1, 6, {});
  for (size_t i = 0; i < t.rows.size(); ++i) EXPECT_EQ(t.rows[i].bic, t2.rows[i].bic);
}

TEST(Gmr, SingleGaussianIsLinearRegression) {
  Gmm g;
  g.priors = Eigen::VectorXd::Ones(1);
  g.means = Eigen::Vector2d(1.0, 2.0);
  Eigen::Matrix2d S;
  S << 2.0, 0.6, 0.6, 1.0;
  g.covs = {S};
  Eigen::MatrixXd in(1, 3);
  in << 0.0, 1.0, 3.0;
  const Eigen::MatrixXd out = gmr(g, in);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(out(0, j), 2.0 + 0.3 * (in(0, j) - 1.0), 1e-14);
}

TEST(SedsInit, DiagonalNegativeAndFeasible) {
  // joint data [x; xd] from a linear system xd = A x, A stable with coupling
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix2d A;
  A << -1.0, 0.5, -0.5, -2.0;
  Eigen::MatrixXd X(4, 600);
  for (int j = 0; j < 600; ++j) {
    Eigen::Vector2d x(n(rng) + (j % 3) * 2.0, n(rng));
    X.col(j) << x, A * x + 0.05 * Eigen::Vector2d(n(rng), n(rng));
  }
  const EmResult r = fit_gmm(X, 3, {});
  const Gmm g = seds_initial_guess(r.gmm);
  validate(g);
  for (int k = 0; k < g.k(); ++k) {
    const Eigen::MatrixXd& S = g.covs[k];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        if (i != j && std::abs(i - j) != 2) {
          EXPECT_EQ(S(i, j), 0.0);
        }
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(S(i, i), r.gmm.covs[k](i, i));
      EXPECT_LT(S(2 + i, i), 0.0);
      EXPECT_EQ(S(2 + i, i), S(i, 2 + i));
      EXPECT_GE(std::abs(S(2 + i, i)), std::min(std::abs(r.gmm.covs[k](2 + i, i)), 0.99 * std::sqrt(S(i, i) * S(2 + i, 2 + i))) - 1e-15);
    }
    const Eigen::MatrixXd Ak = S.bottomLeftCorner(2, 2) * S.topLeftCorner(2, 2).inverse();
    EXPECT_LT((g.means.col(k).tail(2) - Ak * g.means.col(k).head(2)).norm(), 1e-12);
  }
  TrainingSet ts;
  ts.target = Eigen::Vector2d(1.0, 2.0);
  ts.scale = 0.5;
  const DsModel m = ds_from_gmm(g, ts, "init");
  EXPECT_LT(m.stability_margin, 0.0);
  EXPECT_EQ(m.d, 2);
  Gmm odd;
  odd.priors = Eigen::VectorXd::Ones(1);
  odd.means = Eigen::MatrixXd::Zero(3, 1);
  odd.covs = {Eigen::MatrixXd::Identity(3, 3)};
  EXPECT_THROW(seds_initial_guess(odd), Error);
}
