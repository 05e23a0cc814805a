// The evaluator's real-time promise (ds.hpp): velocity and velocity_jacobian allocate nothing, with the shaping on,
// for every dimension. Counted by interposing malloc in this test executable (glibc: __libc_malloc is the real one;
// Eigen and operator new both allocate through malloc).
#include "pbd/seds/ds.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <random>

extern "C" void* __libc_malloc(std::size_t size);

namespace {
thread_local bool g_counting = false;
thread_local long g_allocations = 0;
}  // namespace

extern "C" void* malloc(std::size_t size) {
  if (g_counting) ++g_allocations;
  return __libc_malloc(size);
}

namespace {

using namespace pbd::seds;

DsModel model(int d, int K, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  DsModel m;
  m.d = d;
  m.priors = Eigen::VectorXd::Constant(K, 1.0 / K);
  m.mu.resize(d, K);
  for (int k = 0; k < K; ++k) {
    for (int i = 0; i < d; ++i) m.mu(i, k) = n(rng);
    m.sigma.push_back(0.3 * Eigen::MatrixXd::Identity(d, d));
    Eigen::MatrixXd S(d, d);
    for (int i = 0; i < d * d; ++i) S(i) = 0.5 * n(rng);
    m.A.push_back(-Eigen::MatrixXd::Identity(d, d) + (S - S.transpose()));
  }
  m.P = Eigen::MatrixXd::Identity(d, d);
  m.P(0, 0) = 1.5;  // a learned P: the P-norm branch of the minimum rate
  for (auto& A : m.A) A = (m.P.inverse() * (-Eigen::MatrixXd::Identity(d, d) + 0.2 * (A - A.transpose()))).eval();
  m.target = Eigen::VectorXd::Zero(d);
  m.scale = 2.0;
  m.shaping.max_speed = 1.5;
  m.shaping.speed_onset = 1.0;
  m.shaping.min_rate = 2.0;
  m.shaping.rate_radius = 0.5;
  m.shaping.approach_rate = 1.5;
  return m;
}

}  // namespace

TEST(DsRealtime, VelocityAndJacobianAllocateNothing) {
  for (int d = 1; d <= kMaxDim; ++d) {
    const DsModel m = model(d, 6, static_cast<std::uint64_t>(d));
    ASSERT_LT(stability_margin(m), 0.0);
    const DsEvaluator ds(m);
    std::mt19937_64 rng(d);
    std::normal_distribution<double> n(0.0, 3.0);
    Eigen::MatrixXd pts(d, 64);
    for (Eigen::Index i = 0; i < pts.size(); ++i) pts(i) = n(rng);
    Eigen::VectorXd xd(d);
    Eigen::MatrixXd J(d, d);
    double raw[kMaxDim], out[kMaxDim];
    double sink = 0;
    g_allocations = 0;
    g_counting = true;
    for (Eigen::Index j = 0; j < pts.cols(); ++j) {
      ds.velocity(pts.col(j), xd);
      ds.velocity_jacobian(pts.col(j), xd, J);
      for (int i = 0; i < d; ++i) raw[i] = pts(i, j);
      ds.velocity(raw, out);
      sink += xd(0) + J(0, 0) + out[0];
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 0) << "d = " << d;
    EXPECT_TRUE(std::isfinite(sink));
  }
  // the counter works: an allocating call is seen
  g_allocations = 0;
  g_counting = true;
  const Eigen::VectorXd v = DsEvaluator(model(2, 2, 1))(Eigen::Vector2d(1.0, 2.0));
  g_counting = false;
  EXPECT_GT(g_allocations, 0);
  EXPECT_EQ(v.size(), 2);
}
