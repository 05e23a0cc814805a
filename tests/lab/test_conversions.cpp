// pbd::lab conversions: the IDL's inverse conventions (scale, stability margin sign) handled once, both ways; a v2
// DsModel carries the velocity shaping and the model file; the recorder's take keeps orientation and joints.
#include <pbd/lab/conversions.hpp>
#include <pbd/seds/ds.hpp>
#include <pbd/topic_traits.hpp>

#include <gtest/gtest.h>

namespace {

pbd::seds::ModelFile model() {
  pbd::seds::ModelFile f;
  auto& m = f.model;
  m.name = "arc";
  m.d = 3;
  m.priors = Eigen::Vector2d(0.4, 0.6);
  m.mu = Eigen::MatrixXd(3, 2);
  m.mu << 0.1, -0.2, 0.3, 0.0, -0.5, 0.25;
  m.sigma = {Eigen::Matrix3d::Identity() * 0.2, Eigen::Matrix3d::Identity() * 0.3};
  Eigen::Matrix3d a1 = -Eigen::Matrix3d::Identity();
  a1(0, 1) = 0.5;
  a1(1, 0) = -0.5;
  m.A = {a1, -2.0 * Eigen::Matrix3d::Identity()};
  m.P = Eigen::Matrix3d::Identity();
  m.target = Eigen::Vector3d(0.5, -0.2, 0.4);
  m.scale = 0.125;
  m.objective = pbd::seds::Objective::Mse;
  m.stability = pbd::seds::StabilityMode::Parametrised;
  m.solver = "nlopt:lbfgs";
  m.shaping.min_rate = 0.5;
  m.shaping.rate_radius = 0.01;
  m.shaping.max_speed = 0.3;
  m.shaping.speed_onset = 0.2;
  m.shaping.approach_rate = 0.3;
  m.stability_margin = pbd::seds::stability_margin(m);
  f.metrics["vrmse"] = 0.01;
  return f;
}

void expect_same(const pbd::seds::DsModel& a, const pbd::seds::DsModel& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.d, b.d);
  EXPECT_DOUBLE_EQ(a.scale, b.scale);
  EXPECT_TRUE(a.priors.isApprox(b.priors));
  EXPECT_TRUE(a.mu.isApprox(b.mu));
  EXPECT_TRUE(a.target.isApprox(b.target));
  for (int k = 0; k < a.k(); ++k) {
    EXPECT_TRUE(a.A[k].isApprox(b.A[k]));
    EXPECT_TRUE(a.sigma[k].isApprox(b.sigma[k]));
  }
  EXPECT_EQ(a.shaping, b.shaping);
  EXPECT_EQ(a.objective, b.objective);
  EXPECT_EQ(a.stability, b.stability);
}

}  // namespace

TEST(LabConversions, DsModelConventionsAreTheInverseOfSedsAndRoundTrip) {
  const pbd::seds::ModelFile f = model();
  const pbd::msg::DsModel m = pbd::lab::to_msg(f, "arc-set", 42);
  EXPECT_EQ(m.schema_version(), pbd::TopicTraits<pbd::msg::DsModel>::schema_version);
  EXPECT_EQ(m.schema_version(), 2);
  EXPECT_DOUBLE_EQ(m.scale(), 8.0);                              // 1 / 0.125
  EXPECT_GT(m.stability_margin(), 0.0);                          // IDL: > 0 is stable
  EXPECT_DOUBLE_EQ(m.stability_margin(), -pbd::seds::stability_margin(f.model));
  EXPECT_EQ(m.means().size(), 2u * 6u);
  EXPECT_EQ(m.covariances().size(), 2u * 36u);
  EXPECT_DOUBLE_EQ(m.shaping().max_speed(), 0.3);
  EXPECT_EQ(m.stability(), "parametrised");
  EXPECT_FALSE(m.model_file().empty());
  // through the model file (authoritative) ...
  expect_same(pbd::lab::from_msg(m).model, f.model);
  // ... and from the fields alone (a writer that sends no file)
  pbd::msg::DsModel fields = m;
  fields.model_file("");
  expect_same(pbd::lab::from_msg(fields).model, f.model);
  // an unstable model is refused from the fields
  fields.a_matrices()[0] = 5.0;
  EXPECT_THROW(pbd::lab::from_msg(fields), pbd::seds::Error);
  fields = m;
  fields.model_file("");
  fields.priors().pop_back();
  EXPECT_THROW(pbd::lab::from_msg(fields), pbd::seds::Error);
}

TEST(LabConversions, DemonstrationKeepsOrientationAndJoints) {
  pbd::recorder::Demonstration d;
  d.dataset = "arc";
  d.index = 3;
  d.time_s = {0, 0.008};
  d.positions = {1, 2, 3, 4, 5, 6};
  d.orientations = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  d.joints = std::vector<double>(12, 0.5);
  const pbd::msg::Demonstration m = pbd::lab::to_msg(d);
  EXPECT_EQ(m.schema_version(), 2);
  EXPECT_EQ(m.dim(), 3u);
  EXPECT_EQ(m.orientations().size(), 6u);
  EXPECT_EQ(m.joints().size(), 12u);
  const pbd::preprocessor::RawDemo r = pbd::lab::from_msg(m);
  EXPECT_EQ(r.index, 3);
  EXPECT_EQ(r.positions, d.positions);
  EXPECT_EQ(r.joints, d.joints);   // the preprocessor's input: joints trains on these
  const pbd::msg::Demonstration j = pbd::lab::to_msg(d, true);
  EXPECT_EQ(j.dim(), 6u);
  EXPECT_EQ(j.units(), "rad");
  EXPECT_EQ(j.frame(), "joints");
  EXPECT_EQ(j.positions(), d.joints);
}

TEST(LabConversions, TrainingSetCarriesTheScaleAndRequestsTheStability) {
  pbd::preprocessor::TrainingSetMsg s;
  s.dataset = "arc";
  s.dim = 3;
  s.preprocessing = {{"trim_speed", "0.01"}, {"scale", "0.25"}};
  const pbd::msg::TrainingSet m = pbd::lab::to_msg(s, 7);
  EXPECT_EQ(m.schema_version(), 2);
  EXPECT_DOUBLE_EQ(m.scale(), 0.25);
  EXPECT_EQ(pbd::lab::from_msg(m).preprocessing, s.preprocessing);
  pbd::msg::TrainRequest q;
  q.request_id("r1");
  q.objective(pbd::msg::OBJECTIVE_MSE);
  q.stability("lyapunov");
  const pbd::trainer::TrainRequest r = pbd::lab::from_msg(q);
  EXPECT_EQ(r.objective, "mse");
  ASSERT_EQ(r.options.size(), 1u);
  EXPECT_EQ(r.options[0].first, "stability");
  EXPECT_EQ(r.options[0].second, "lyapunov");
}
