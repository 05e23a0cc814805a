// Tests of the synthetic demonstration generators.
#include "pbd/seds/synthetic.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace pbd::seds;

TEST(Synthetic, DefaultsAreCleanAndEndAtTarget) {
  SyntheticOptions o;
  const DemoSet s = make_synthetic_demos(o);
  ASSERT_EQ(s.demos.size(), 4u);
  EXPECT_EQ(s.dim(), 2);
  for (const Demo& d : s.demos) {
    ASSERT_EQ(d.pos.cols(), 200);
    ASSERT_EQ(static_cast<int>(d.t.size()), 200);
    EXPECT_NEAR(d.pos.col(199).norm(), 0.0, 1e-12);
    EXPECT_NEAR(d.t[1] - d.t[0], 0.01, 1e-15);
    for (size_t j = 1; j < d.t.size(); ++j) EXPECT_GT(d.t[j], d.t[j - 1]);
  }
  // different start points
  EXPECT_GT((s.demos[0].pos.col(0) - s.demos[1].pos.col(0)).norm(), 1e-3);
}

TEST(Synthetic, SeededAndDeterministic) {
  SyntheticOptions o;
  o.noise_std = 0.01;
  o.length_jitter = 0.2;
  o.rate_jitter = 0.2;
  const DemoSet a = make_synthetic_demos(o), b = make_synthetic_demos(o);
  ASSERT_EQ(a.demos.size(), b.demos.size());
  for (size_t n = 0; n < a.demos.size(); ++n) {
    EXPECT_EQ(a.demos[n].pos, b.demos[n].pos);
    EXPECT_EQ(a.demos[n].t, b.demos[n].t);
  }
  o.seed = 2;
  const DemoSet c = make_synthetic_demos(o);
  EXPECT_NE(a.demos[0].pos.col(0), c.demos[0].pos.col(0));
}

TEST(Synthetic, VelocityMatchesFiniteDifferenceAllShapesAndDims) {
  for (SyntheticShape sh : {SyntheticShape::SShape, SyntheticShape::CShape, SyntheticShape::Angle,
                            SyntheticShape::Spiral, SyntheticShape::Line, SyntheticShape::Linear}) {
    for (int d = 1; d <= 7; ++d) {
      SyntheticOptions o;
      o.shape = sh;
      o.dim = d;
      o.points = 2000;
      o.n_demos = 2;
      const DemoSet s = make_synthetic_demos(o);
      ASSERT_EQ(s.dim(), d);
      for (const Demo& dm : s.demos) {
        double peak = dm.vel.colwise().norm().maxCoeff();
        for (int j = 1; j + 1 < dm.pos.cols(); j += 37) {
          const Eigen::VectorXd fd = (dm.pos.col(j + 1) - dm.pos.col(j - 1)) / (dm.t[j + 1] - dm.t[j - 1]);
          EXPECT_LT((fd - dm.vel.col(j)).norm(), 2e-2 * peak) << to_string(sh) << " d=" << d << " j=" << j;
        }
        if (sh != SyntheticShape::Linear) {
          EXPECT_LT(dm.pos.col(dm.pos.cols() - 1).norm(), 1e-12);
        }
      }
    }
  }
}

TEST(Synthetic, PausesUnitsTargetJitter) {
  SyntheticOptions o;
  o.pause_start = 10;
  o.pause_end = 7;
  o.units_scale = 1000.0;
  o.units = "mm";
  o.target = Eigen::Vector2d(5.0, -3.0);
  o.length_jitter = 0.3;
  o.rate_jitter = 0.3;
  const DemoSet s = make_synthetic_demos(o);
  EXPECT_EQ(s.units, "mm");
  bool lengths_differ = false, rates_differ = false;
  for (const Demo& d : s.demos) {
    const int N = static_cast<int>(d.pos.cols());
    for (int j = 1; j < 10; ++j) EXPECT_EQ(d.pos.col(j), d.pos.col(0));
    for (int j = N - 7; j < N; ++j) EXPECT_EQ(d.pos.col(j), d.pos.col(N - 1));
    EXPECT_NEAR((d.pos.col(N - 1) - o.target).norm(), 0.0, 1e-9);
    EXPECT_GT((d.pos.col(0) - o.target).norm(), 300.0);  // millimetres
    if (N != static_cast<int>(s.demos[0].pos.cols())) lengths_differ = true;
    if (std::abs((d.t[1] - d.t[0]) - (s.demos[0].t[1] - s.demos[0].t[0])) > 1e-9) rates_differ = true;
  }
  EXPECT_TRUE(lengths_differ);
  EXPECT_TRUE(rates_differ);
}

TEST(Synthetic, LinearSystemExact) {
  const Eigen::MatrixXd A = default_stable_matrix(3);
  EXPECT_LT((A + A.transpose()).eval().selfadjointView<Eigen::Lower>().eigenvalues().maxCoeff(), 0.0);
  Eigen::MatrixXd starts(3, 2);
  starts << 1, 0, 0, 1, 0.5, -0.5;
  const DemoSet s = make_linear_demos(A, starts, 101, 4.0);
  ASSERT_EQ(s.demos.size(), 2u);
  for (const Demo& d : s.demos)
    for (int j = 0; j < 101; ++j) EXPECT_LT((d.vel.col(j) - A * d.pos.col(j)).norm(), 1e-14);
  EXPECT_LT((s.demos[0].pos.col(0) - starts.col(0)).norm(), 1e-15);
  // decays
  EXPECT_LT(s.demos[0].pos.col(100).norm(), 0.1 * s.demos[0].pos.col(0).norm());
}

TEST(Synthetic, BadOptionsThrow) {
  SyntheticOptions o;
  o.dim = 8;
  EXPECT_THROW(make_synthetic_demos(o), Error);
  o.dim = 2;
  o.points = 2;
  EXPECT_THROW(make_synthetic_demos(o), Error);
  o.points = 10;
  o.noise_std = -1;
  EXPECT_THROW(make_synthetic_demos(o), Error);
  EXPECT_THROW(parse_synthetic_shape("blob"), Error);
  EXPECT_EQ(parse_synthetic_shape("S_Shape"), SyntheticShape::SShape);
}
