// Tests of preprocessing.
#include "pbd/seds/preprocess.hpp"
#include "pbd/seds/synthetic.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace pbd::seds;

namespace {
std::string error_of(const DemoSet& s, const PreprocessOptions& o) {
  try {
    preprocess(s, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Preprocess, ForwardDifferenceAsInReport) {
  std::vector<double> t = {0.0, 0.5, 1.5, 2.0};
  Eigen::MatrixXd p(1, 4);
  p << 0.0, 1.0, 3.0, 2.0;
  const Eigen::MatrixXd v = forward_difference(p, t);
  EXPECT_DOUBLE_EQ(v(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(v(0, 1), 2.0);
  EXPECT_DOUBLE_EQ(v(0, 2), -2.0);
  EXPECT_DOUBLE_EQ(v(0, 3), 0.0);
}

TEST(Preprocess, SavitzkyGolayExactOnPolynomialsNonUniform) {
  std::vector<double> t;
  double tt = 0;
  for (int j = 0; j < 40; ++j) { t.push_back(tt); tt += 0.05 + 0.02 * (j % 3); }
  Eigen::MatrixXd p(2, 40);
  for (int j = 0; j < 40; ++j) p.col(j) << 1 + 2 * t[j] - t[j] * t[j] + 0.5 * std::pow(t[j], 3), 3 * t[j];
  Eigen::MatrixXd sm;
  const Eigen::MatrixXd v = savitzky_golay(p, t, 7, 3, &sm);
  for (int j = 0; j < 40; ++j) {
    EXPECT_NEAR(v(0, j), 2 - 2 * t[j] + 1.5 * t[j] * t[j], 1e-9) << j;
    EXPECT_NEAR(v(1, j), 3.0, 1e-9);
  }
  EXPECT_LT((sm - p).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(savitzky_golay(p, t, 6, 3), Error);
  EXPECT_THROW(savitzky_golay(p, t, 41, 3), Error);
}

TEST(Preprocess, SavitzkyGolaySmoothsNoise) {
  SyntheticOptions so;
  so.noise_std = 0.002;
  so.points = 400;
  const DemoSet s = make_synthetic_demos(so);
  const Demo& d = s.demos[0];
  const Eigen::MatrixXd fd = forward_difference(d.pos, d.t);
  const Eigen::MatrixXd sg = savitzky_golay(d.pos, d.t, 21, 2);
  const double efd = (fd - d.vel).leftCols(399).norm(), esg = (sg - d.vel).leftCols(399).norm();
  EXPECT_LT(esg, 0.3 * efd);
}

TEST(Preprocess, NormalisesToTargetAndScale) {
  SyntheticOptions so;
  so.units_scale = 1000.0;
  so.units = "mm";
  so.target = Eigen::Vector2d(100.0, -50.0);
  DemoSet s = make_synthetic_demos(so);
  PreprocessOptions o;
  const TrainingSet ts = preprocess(s, o);
  EXPECT_EQ(ts.units, "mm");
  EXPECT_LT((ts.target - so.target).norm(), 1e-9);
  EXPECT_EQ(ts.size(), 4 * 200);
  EXPECT_EQ(ts.lengths, std::vector<int>(4, 200));
  // RMS of normalised distances is 1
  EXPECT_NEAR(std::sqrt(ts.x.colwise().squaredNorm().mean()), 1.0, 1e-12);
  // x = target + scale x̃ reproduces the data
  EXPECT_LT((ts.target + ts.scale * ts.x.col(5) - s.demos[0].pos.col(5)).norm(), 1e-9);
  // velocity scaled the same way
  const Eigen::MatrixXd fd = forward_difference(s.demos[0].pos, s.demos[0].t);
  EXPECT_LT((ts.xd.col(5) * ts.scale - fd.col(5)).norm(), 1e-9);
  EXPECT_NE(ts.preprocessing.find("forward-difference"), std::string::npos) << ts.preprocessing;
  EXPECT_NE(ts.preprocessing.find("scale=rms"), std::string::npos) << ts.preprocessing;
  o.scale_mode = ScaleMode::MaxDistance;
  const TrainingSet tm = preprocess(s, o);
  EXPECT_NEAR(tm.x.colwise().norm().maxCoeff(), 1.0, 1e-12);
  o.scale_mode = ScaleMode::Fixed;
  o.fixed_scale = 10.0;
  EXPECT_DOUBLE_EQ(preprocess(s, o).scale, 10.0);
  o.scale_mode = ScaleMode::None;
  EXPECT_DOUBLE_EQ(preprocess(s, o).scale, 1.0);
}

TEST(Preprocess, TrimsStillEnds) {
  SyntheticOptions so;
  so.pause_start = 30;
  so.pause_end = 20;
  so.n_demos = 2;
  const DemoSet s = make_synthetic_demos(so);
  PreprocessOptions o;
  o.trim_speed = 0.01;
  const TrainingSet ts = preprocess(s, o);
  for (int len : ts.lengths) {
    EXPECT_LT(len, 200);  // pauses gone and the slow min-jerk tails trimmed a little
    EXPECT_GT(len, 150);
  }
  EXPECT_DOUBLE_EQ(ts.t[0].front(), 0.0);
  EXPECT_NE(ts.preprocessing.find("trim"), std::string::npos);
  // the first kept sample moves
  EXPECT_GT(ts.xd.col(0).norm(), 0.0);
}

TEST(Preprocess, ResampleByTimeAndArcLength) {
  SyntheticOptions so;
  so.length_jitter = 0.3;
  so.n_demos = 3;
  const DemoSet s = make_synthetic_demos(so);
  PreprocessOptions o;
  o.resample = ResampleMode::Time;
  o.resample_points = 100;
  const TrainingSet ts = preprocess(s, o);
  EXPECT_EQ(ts.lengths, std::vector<int>(3, 100));
  for (const auto& t : ts.t) EXPECT_NEAR(t[1] - t[0], t.back() / 99.0, 1e-12);
  o.resample = ResampleMode::ArcLength;
  const DemoSet prepared = prepare_demos(s, o);
  for (const Demo& d : prepared.demos) {
    ASSERT_EQ(d.pos.cols(), 100);
    const Eigen::VectorXd seg = (d.pos.rightCols(99) - d.pos.leftCols(99)).colwise().norm();
    // equal chord lengths up to the polyline's curvature
    EXPECT_LT(seg.maxCoeff() / seg.minCoeff(), 1.05);
    for (int j = 1; j < 100; ++j) EXPECT_GT(d.t[j], d.t[j - 1]);
  }
  // resample of a straight line at uniform speed is exact
  Demo line;
  for (int j = 0; j < 5; ++j) line.t.push_back(j);
  line.pos.resize(1, 5);
  line.pos << 0, 1, 2, 3, 4;
  const Demo r = resample(line, 9, ResampleMode::ArcLength);
  for (int i = 0; i < 9; ++i) {
    EXPECT_NEAR(r.pos(0, i), 0.5 * i, 1e-15);
    EXPECT_NEAR(r.t[i], 0.5 * i, 1e-15);
  }
}

TEST(Preprocess, EndsFarApartNameTheDemo) {
  SyntheticOptions so;
  so.n_demos = 4;
  DemoSet s = make_synthetic_demos(so);
  s.demos[2].pos.colwise() += Eigen::Vector2d(0.15, 0.0);  // ends 0.15 away (others 0.0375 from the mean)
  const std::string e = error_of(s, {});
  EXPECT_NE(e.find("demo 2"), std::string::npos) << e;
  EXPECT_NE(e.find("end_tolerance"), std::string::npos) << e;
  PreprocessOptions o;
  o.end_tolerance = 0.5;
  EXPECT_EQ(error_of(s, o), "");
  o.end_tolerance = 0.05;
  o.target = Eigen::Vector2d::Zero();
  EXPECT_NE(error_of(s, o).find("demo 2"), std::string::npos);
  o.end_tolerance = 0;
  o.shift_to_target = true;
  const DemoSet p = prepare_demos(s, o);
  for (const Demo& d : p.demos) EXPECT_LT(d.pos.rightCols(1).norm(), 1e-12);
}

TEST(Preprocess, ValidateAndOptionErrors) {
  SyntheticOptions so;
  so.n_demos = 3;
  DemoSet s = make_synthetic_demos(so);
  DemoSet bad = s;
  bad.demos[1].t[5] = bad.demos[1].t[4];
  std::string e = error_of(bad, {});
  EXPECT_NE(e.find("demo 1"), std::string::npos) << e;
  EXPECT_NE(e.find("sample 6"), std::string::npos) << e;
  bad = s;
  bad.demos[2].pos(0, 7) = std::nan("");
  e = error_of(bad, {});
  EXPECT_NE(e.find("demo 2"), std::string::npos) << e;
  EXPECT_NE(e.find("sample 8"), std::string::npos) << e;
  bad = s;
  bad.demos[1].pos = Eigen::MatrixXd::Zero(3, 200);
  EXPECT_NE(error_of(bad, {}).find("differs"), std::string::npos);
  bad = s;
  bad.demos[0].pos = bad.demos[0].pos.leftCols(2).eval();
  bad.demos[0].t.resize(2);
  EXPECT_NE(error_of(bad, {}).find("at least 3"), std::string::npos);
  EXPECT_THROW(preprocess(DemoSet{}, {}), Error);
  PreprocessOptions o;
  o.resample = ResampleMode::Time;
  EXPECT_THROW(preprocess(s, o), Error);
  o = {};
  o.velocity = VelocityMethod::Recorded;
  EXPECT_NO_THROW(preprocess(s, o));
  DemoSet nov = s;
  nov.demos[1].vel.resize(0, 0);
  EXPECT_NE(error_of(nov, o).find("demo 1"), std::string::npos);
  o = {};
  o.target = Eigen::Vector3d::Zero();
  EXPECT_THROW(preprocess(s, o), Error);
  o = {};
  o.subsample = 3;
  const TrainingSet ts = preprocess(s, o);
  EXPECT_EQ(ts.lengths[0], 68);  // 0,3,...,198 (67) + last
}
