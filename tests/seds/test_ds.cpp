// Tests of the dynamical-system evaluator and reproduction.
#include "pbd/seds/ds.hpp"
#include "pbd/seds/synthetic.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace pbd::seds;

namespace {

DsModel random_model(int d, int K, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.2, 1.0);
  DsModel m;
  m.name = "rand";
  m.d = d;
  m.priors.resize(K);
  m.mu.resize(d, K);
  for (int k = 0; k < K; ++k) {
    m.priors(k) = u(rng);
    for (int i = 0; i < d; ++i) m.mu(i, k) = n(rng);
    Eigen::MatrixXd L(d, d);
    for (int i = 0; i < d * d; ++i) L(i) = 0.5 * n(rng);
    m.sigma.push_back(L * L.transpose() + 0.2 * Eigen::MatrixXd::Identity(d, d));
    Eigen::MatrixXd M(d, d), S(d, d);
    for (int i = 0; i < d * d; ++i) { M(i) = 0.5 * n(rng); S(i) = 0.5 * n(rng); }
    m.A.push_back(-(M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(d, d)) + (S - S.transpose()));
  }
  m.priors /= m.priors.sum();
  m.P = Eigen::MatrixXd::Identity(d, d);
  m.target = Eigen::VectorXd::LinSpaced(d, 0.5, -0.5);
  m.scale = 2.0;
  return m;
}

}  // namespace

TEST(Ds, SingleComponentIsLinear) {
  DsModel m = random_model(3, 1, 1);
  const DsEvaluator ds(m);
  const Eigen::Vector3d x(1.0, -2.0, 0.3);
  const Eigen::VectorXd f = ds(x);
  const Eigen::VectorXd expect = m.scale * m.A[0] * ((x - m.target) / m.scale);
  EXPECT_LT((f - expect).norm(), 1e-13);
  EXPECT_LT((ds.jacobian(x) - m.A[0]).norm(), 1e-13);
  // f at the target is zero
  EXPECT_LT(ds(m.target).norm(), 1e-15);
}

TEST(Ds, MatchesDirectFormulaAllDims) {
  for (int d = 1; d <= 7; ++d) {
    const DsModel m = random_model(d, 4, 10 + d);
    const DsEvaluator ds(m);
    std::mt19937_64 rng(d);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd x(d);
      for (int i = 0; i < d; ++i) x(i) = 2.0 * n(rng);
      const Eigen::VectorXd xn = (x - m.target) / m.scale;
      Eigen::VectorXd w(4), f = Eigen::VectorXd::Zero(d);
      for (int k = 0; k < 4; ++k) {
        const Eigen::VectorXd df = xn - m.mu.col(k);
        w(k) = m.priors(k) * std::exp(-0.5 * df.dot(m.sigma[k].inverse() * df)) /
               std::sqrt(std::pow(2 * M_PI, d) * m.sigma[k].determinant());
      }
      w /= w.sum();
      for (int k = 0; k < 4; ++k) f += w(k) * m.A[k] * xn;
      f *= m.scale;
      EXPECT_LT((ds(x) - f).norm(), 1e-12 * (1 + f.norm())) << "d=" << d;
      Eigen::VectorXd h(4);
      ds.gating(x, h);
      EXPECT_LT((h - w).norm(), 1e-12);
    }
  }
}

TEST(Ds, JacobianMatchesFiniteDifferences) {
  for (int d = 1; d <= 7; ++d) {
    const DsModel m = random_model(d, 5, 100 + d);
    const DsEvaluator ds(m);
    std::mt19937_64 rng(d);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::VectorXd x(d);
    for (int i = 0; i < d; ++i) x(i) = n(rng);
    const Eigen::MatrixXd J = ds.jacobian(x);
    Eigen::MatrixXd Jfd(d, d);
    const double h = 1e-6;
    for (int i = 0; i < d; ++i) {
      Eigen::VectorXd xp = x, xm = x;
      xp(i) += h;
      xm(i) -= h;
      Jfd.col(i) = (ds(xp) - ds(xm)) / (2 * h);
    }
    EXPECT_LT((J - Jfd).norm(), 1e-6 * (1 + J.norm())) << "d=" << d;
  }
}

TEST(Ds, FarFromAllGaussiansIsFinite) {
  const DsModel m = random_model(2, 3, 7);
  const DsEvaluator ds(m);
  for (double r : {1e2, 1e4, 1e8, 1e12}) {
    const Eigen::Vector2d x(r, -r);
    const Eigen::VectorXd f = ds(x);
    EXPECT_TRUE(f.allFinite()) << r;
    EXPECT_TRUE(ds.jacobian(x).allFinite()) << r;
    Eigen::VectorXd h(3);
    ds.gating(x, h);
    EXPECT_NEAR(h.sum(), 1.0, 1e-12);
    // stable system: velocity points back towards the target
    EXPECT_LT(f.dot(x - m.target), 0.0);
  }
}

TEST(Ds, StabilityMarginAndValidation) {
  DsModel m = random_model(3, 2, 3);
  EXPECT_LT(stability_margin(m), 0.0);
  const double expect = std::max(
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m.A[0] + m.A[0].transpose()).eigenvalues().maxCoeff(),
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m.A[1] + m.A[1].transpose()).eigenvalues().maxCoeff());
  EXPECT_DOUBLE_EQ(stability_margin(m), expect);
  DsModel u = m;
  u.A[1] = Eigen::Matrix3d::Identity();
  EXPECT_NEAR(stability_margin(u), 2.0, 1e-12);
  // P-weighted
  DsModel p = m;
  p.P = Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal();
  const Eigen::MatrixXd B = m.A[0].transpose() * p.P + p.P * m.A[0];
  EXPECT_GE(stability_margin(p), Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(B).eigenvalues().maxCoeff() - 1e-12);
  DsModel bad = m;
  bad.sigma[0] = -Eigen::Matrix3d::Identity();
  EXPECT_THROW(DsEvaluator{bad}, Error);
  bad = m;
  bad.target = Eigen::Vector2d::Zero();
  EXPECT_THROW(DsEvaluator{bad}, Error);
  bad = m;
  bad.d = 8;
  EXPECT_THROW(DsEvaluator{bad}, Error);
  bad = m;
  bad.scale = 0;
  EXPECT_THROW(DsEvaluator{bad}, Error);
}

TEST(Ds, ReproduceLinearExactly) {
  // one Gaussian, A from the synthetic generator: RK4 matches the exact solution
  DsModel m;
  m.d = 2;
  m.priors = Eigen::VectorXd::Ones(1);
  m.mu = Eigen::MatrixXd::Zero(2, 1);
  m.sigma = {Eigen::Matrix2d::Identity()};
  m.A = {default_stable_matrix(2)};
  m.target = Eigen::Vector2d::Zero();
  Eigen::MatrixXd starts(2, 1);
  starts << 1.0, 0.5;
  const DemoSet ref = make_linear_demos(m.A[0], starts, 101, 2.0);
  const DsEvaluator ds(m);
  const Trajectory tr = reproduce_on_grid(ds, starts.col(0), ref.demos[0].t, Integrator::Rk4);
  EXPECT_LT((tr.x - ref.demos[0].pos).cwiseAbs().maxCoeff(), 1e-8);
  const Trajectory te = reproduce_on_grid(ds, starts.col(0), ref.demos[0].t, Integrator::Euler);
  EXPECT_LT((te.x - ref.demos[0].pos).cwiseAbs().maxCoeff(), 2e-2);
  EXPECT_GT((te.x - ref.demos[0].pos).cwiseAbs().maxCoeff(), 1e-4);

  ReproduceOptions o;
  o.dt = 0.01;
  o.max_time = 50;
  o.tolerance = 1e-3;
  const Trajectory c = reproduce(ds, starts.col(0), o);
  EXPECT_TRUE(c.converged);
  EXPECT_LT((c.x.rightCols(1) - m.target).norm(), 1e-3);
  EXPECT_GT(c.time_to_converge, 1.0);
  EXPECT_NEAR(c.t.back(), c.time_to_converge, 1e-12);
  o.tolerance = 0;
  o.max_time = 1.0;
  const Trajectory nc = reproduce(ds, starts.col(0), o);
  EXPECT_FALSE(nc.converged);
  EXPECT_EQ(nc.t.size(), 101u);
  o.dt = 0;
  EXPECT_THROW(reproduce(ds, starts.col(0), o), Error);
}

TEST(Ds, MovedTargetShiftsTheAttractor) {
  const DsModel m = random_model(3, 3, 21);
  DsEvaluator ds(m);
  const Eigen::Vector3d t2(5.0, -1.0, 2.0);
  ASSERT_TRUE(ds.set_target(t2));
  EXPECT_FALSE(ds.set_target(Eigen::Vector2d::Zero()));
  EXPECT_EQ(ds.target(), Eigen::VectorXd(t2));
  ReproduceOptions o;
  o.max_time = 200;
  o.tolerance = 1e-4;
  const Trajectory tr = reproduce(ds, Eigen::Vector3d(0, 0, 0), o);
  EXPECT_TRUE(tr.converged);
  EXPECT_LT((tr.x.rightCols(1) - t2).norm(), 1e-4);
  // translation invariance: f(x + Δ) with moved target equals f(x) with the original target
  const DsEvaluator ds0(m);
  const Eigen::Vector3d x(0.3, 0.2, -0.1);
  EXPECT_LT((ds(x + t2 - m.target) - ds0(x)).norm(), 1e-12);
}

// ---------------------------------------------------------------------------------------------------------------
// Shaping: the speed limit and the minimum contraction rate (types.hpp: VelocityShaping).

namespace {

// A model whose learned field grows linearly away from the data (as every SEDS model does) and crawls near the
// target in one direction (A has a tiny eigenvalue there), in millimetres.
DsModel crawling_model() {
  DsModel m = random_model(2, 3, 5);
  m.scale = 100.0;
  m.target = Eigen::Vector2d(30.0, -20.0);
  m.A[0] << -1e-3, 0.0, 0.0, -2.0;  // component at μ_0: crawls along x̃_0
  m.mu.col(0).setZero();
  m.sigma[0] = 0.05 * Eigen::Matrix2d::Identity();
  m.units = "mm";
  return m;
}

VelocityShaping some_shaping() {
  VelocityShaping s;
  s.max_speed = 150.0;   // mm/s
  s.speed_onset = 100.0;
  s.min_rate = 1.0;      // 1/s
  s.rate_radius = 10.0;  // mm
  s.approach_rate = 0.5;  // 1/s
  return s;
}

}  // namespace

// Far and near points: the speed never exceeds max_speed, stays the learned one below the onset (no boost needed
// there), keeps the direction of the learned field, and V = ‖x − x*‖² still decreases (positive scalar factor).
TEST(DsShaping, SpeedIsBoundedEverywhereAndTheLyapunovFunctionStillDecreases) {
  DsModel m = crawling_model();
  DsModel raw_model = m;
  m.shaping = some_shaping();
  m.shaping.min_rate = 0.0;  // the speed limit alone first
  m.shaping.approach_rate = 0.0;
  const DsEvaluator ds(m), raw(raw_model);
  std::mt19937_64 rng(17);
  std::normal_distribution<double> n(0.0, 1.0);
  int saturated = 0, untouched = 0;
  for (double radius : {1.0, 10.0, 100.0, 1e3, 1e4, 1e6, 1e9}) {
    for (int t = 0; t < 50; ++t) {
      const Eigen::Vector2d x = m.target + radius * Eigen::Vector2d(n(rng), n(rng));
      const Eigen::VectorXd v = ds(x), f = raw(x);
      ASSERT_TRUE(v.allFinite()) << x.transpose();
      EXPECT_LE(v.norm(), m.shaping.max_speed * (1 + 1e-12)) << "at " << x.transpose();
      EXPECT_LT((x - m.target).dot(v), 0.0) << "V does not decrease at " << x.transpose();
      EXPECT_NEAR(v.normalized().dot(f.normalized()), 1.0, 1e-12);  // same direction, same path
      if (f.norm() <= m.shaping.speed_onset) {
        EXPECT_EQ(v, f);
        ++untouched;
      } else {
        EXPECT_LT(v.norm(), f.norm());
        ++saturated;
      }
    }
  }
  EXPECT_GT(saturated, 100);  // far away the learned field is far above the limit
  EXPECT_GT(untouched, 20);   // near the target it is not
  // The far field is at the limit, not crawling: speed above the onset, below the limit.
  const Eigen::VectorXd far = ds(m.target + Eigen::Vector2d(1e7, -3e7));
  EXPECT_GT(far.norm(), m.shaping.speed_onset);
}

// The speed floor: a motion that crawls with the learned field (A with eigenvalue −1e-3 near the target) moves at
// least at v_min(r) and arrives in bounded time; V still decreases at every step.
TEST(DsShaping, MinimumRateMakesACrawlingModelArriveInBoundedTime) {
  DsModel m = crawling_model();
  const DsEvaluator learned(m);
  m.shaping = some_shaping();
  const DsEvaluator ds(m);
  const Eigen::Vector2d x0 = m.target + Eigen::Vector2d(60.0, 0.5);  // on the crawling axis
  ReproduceOptions o;
  o.dt = 0.005;
  o.max_time = 40.0;
  o.tolerance = 0.05;  // mm
  const Trajectory slow = reproduce(learned, x0, o);
  EXPECT_FALSE(slow.converged);
  EXPECT_GT((slow.x.rightCols(1) - m.target).norm(), 1.0);  // still millimetres away after 40 s
  const Trajectory tr = reproduce(ds, x0, o);
  ASSERT_TRUE(tr.converged);
  // heading for the target, the time of a motion at exactly the floor, ∫_ε^r0 dr / q(r) with q = ρ r R/√(r² + R²),
  // bounds it (up to the ≥ 0.9 radial share checked below), and is below the simple bound of types.hpp
  const VelocityShaping& s = m.shaping;
  const double r0 = (x0 - m.target).norm(), R = s.rate_radius, rho = s.min_rate, eps = o.tolerance;
  const auto F = [&](double r) { return std::hypot(r, R) - R * std::log((R + std::hypot(r, R)) / r); };
  const double exact = (F(r0) - F(eps)) / (rho * R), simple = (r0 - eps) / (rho * R) + std::log(r0 / eps) / rho;
  EXPECT_LE(tr.time_to_converge, exact / 0.9 + o.dt);
  EXPECT_LT(exact, simple);
  // along the way the speed floor is met, and here (the crawling axis) the motion heads for the target
  for (Eigen::Index j = 0; j < tr.x.cols(); ++j) {
    const Eigen::VectorXd e = tr.x.col(j) - m.target;
    const double r = e.norm();
    if (r < 1e-9) continue;
    const double floor = s.min_rate * r * s.rate_radius / std::hypot(r, s.rate_radius);
    EXPECT_GE(tr.xd.col(j).norm(), (1 - 1e-9) * floor) << "t = " << tr.t[j];
    EXPECT_GT(-e.dot(tr.xd.col(j)) / r, 0.9 * floor) << "t = " << tr.t[j];
  }
  // and V decreases at every sample: positive factors only
  for (Eigen::Index j = 1; j < tr.x.cols(); ++j)
    EXPECT_LT((tr.x.col(j) - m.target).norm(), (tr.x.col(j - 1) - m.target).norm() + 1e-12);
}

// The Jacobian includes both factors: central differences where the boost blends, is full, and the speed saturates;
// with a learned Lyapunov matrix P the rate is measured in the P-norm.
TEST(DsShaping, JacobianMatchesFiniteDifferencesWithShaping) {
  for (bool with_p : {false, true}) {
    DsModel m = crawling_model();
    if (with_p) {
      m.P << 1.2, 0.3, 0.3, 0.8;
      // keep it provably stable in the P-norm: A_k = −P⁻¹(Q) with Q ≻ 0 gives A_kᵀP + PA_k = −2Q ≺ 0
      for (auto& A : m.A) A = -m.P.inverse() * (0.5 + 0.1 * (&A - &m.A[0])) * Eigen::Matrix2d::Identity();
      m.A[0] = -m.P.inverse() * Eigen::Vector2d(1e-3, 2.0).asDiagonal();
      m.A[0] = 0.5 * (m.A[0] + m.P.inverse() * m.A[0].transpose() * m.P).eval();
      ASSERT_LT(stability_margin(m), 0.0);
    }
    m.shaping = some_shaping();
    const DsEvaluator ds(m);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> n(0.0, 1.0);
    int checked = 0;
    for (double radius : {0.5, 3.0, 10.0, 30.0, 100.0, 400.0}) {
      for (int t = 0; t < 20; ++t) {
        const Eigen::Vector2d x = m.target + radius * Eigen::Vector2d(n(rng), n(rng));
        Eigen::VectorXd f(2);
        Eigen::MatrixXd J(2, 2), Jfd(2, 2);
        ds.velocity_jacobian(x, f, J);
        EXPECT_LT((f - ds(x)).norm(), 1e-12 * (1 + f.norm()));
        const double h = 1e-6 * std::max(1.0, radius);
        for (int i = 0; i < 2; ++i) {
          Eigen::Vector2d xp = x, xm = x;
          xp(i) += h;
          xm(i) -= h;
          Jfd.col(i) = (ds(xp) - ds(xm)) / (2 * h);
        }
        EXPECT_LT((J - Jfd).norm(), 2e-5 * (1 + J.norm())) << "P " << with_p << " at " << x.transpose() << "\n" << J << "\n" << Jfd;
        ++checked;
      }
    }
    EXPECT_EQ(checked, 120);
  }
}

TEST(DsShaping, InvalidShapingIsRefused) {
  DsModel m = crawling_model();
  m.shaping.max_speed = 10.0;
  m.shaping.speed_onset = 12.0;
  EXPECT_THROW(DsEvaluator{m}, Error);
  m.shaping = VelocityShaping{};
  m.shaping.min_rate = 1.0;  // no radius
  EXPECT_THROW(DsEvaluator{m}, Error);
  m.shaping = VelocityShaping{};
  DsEvaluator ds(m);
  VelocityShaping s = some_shaping();
  EXPECT_TRUE(ds.set_shaping(s));
  EXPECT_EQ(ds.shaping(), s);
  s.speed_onset = -1.0;
  EXPECT_FALSE(ds.set_shaping(s));
  EXPECT_EQ(ds.shaping(), some_shaping());
  EXPECT_TRUE(ds.set_shaping(VelocityShaping{}));
}

// The approach term: a flow that circles the target (a linear spiral with a weak radial part) is given the radial
// pull it lacks, so the distance shrinks at least at the approach rate, r(t) ≤ r₀ e^{−ρ_a t}; V still decreases.
TEST(DsShaping, ApproachRateBoundsTheTimeOfASpiral) {
  DsModel m;
  m.d = 2;
  m.priors = Eigen::VectorXd::Ones(1);
  m.mu = Eigen::MatrixXd::Zero(2, 1);
  m.sigma = {Eigen::Matrix2d::Identity()};
  Eigen::Matrix2d A;
  A << -0.01, -3.0, 3.0, -0.01;  // circles at 3 rad/s, approaches at 0.01/s
  m.A = {A};
  m.target = Eigen::Vector2d(1.0, 2.0);
  m.scale = 10.0;
  const DsEvaluator learned(m);
  m.shaping.approach_rate = 0.8;
  const DsEvaluator ds(m);
  const Eigen::Vector2d x0 = m.target + Eigen::Vector2d(20.0, 0.0);
  ReproduceOptions o;
  o.dt = 0.002;
  o.max_time = 10.0;
  const Trajectory slow = reproduce(learned, x0, o), tr = reproduce(ds, x0, o);
  EXPECT_GT((slow.x.rightCols(1) - m.target).norm(), 0.8 * 20.0);  // the learned spiral is still far out
  for (Eigen::Index j = 0; j < tr.x.cols(); ++j) {
    const double r = (tr.x.col(j) - m.target).norm();
    EXPECT_LE(r, 20.0 * std::exp(-0.8 * tr.t[static_cast<std::size_t>(j)]) * (1 + 1e-6)) << "t = " << tr.t[static_cast<std::size_t>(j)];
    if (j == 0) continue;
    EXPECT_LT(r, (tr.x.col(j - 1) - m.target).norm());
  }
  // it only adds what is missing: a flow that already heads in fast enough is left alone
  Eigen::Matrix2d fast;
  fast << -2.0, 0.0, 0.0, -2.0;
  m.A = {fast};
  const DsEvaluator straight(m);
  m.shaping = VelocityShaping{};
  const DsEvaluator plain(m);
  EXPECT_EQ(straight(x0), plain(x0));
}
