// Tests of pbd::preprocessor: demonstrations of unequal lengths go through the learning core's preprocessing; bad
// ones are refused by index with the reason while the others go through; the message maps back for the trainer.
#include "pbd/preprocessor/preprocessor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace pbd::preprocessor;

namespace {

const double kTarget[3] = {0.6, 0.1, 0.2};

// A 3-D demo from a start to (near) the target along a bent path, n samples at 100 Hz.
RawDemo make_demo(int32_t index, int n, std::mt19937& rng, double end_offset = 0.0) {
  std::normal_distribution<double> noise(0.0, 0.0005);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  const double start[3] = {0.3 + u(rng), -0.2 + u(rng), 0.4 + u(rng)};
  const double end[3] = {kTarget[0] + noise(rng) + end_offset, kTarget[1] + noise(rng), kTarget[2] + noise(rng)};
  RawDemo d;
  d.dataset = "angle";
  d.index = index;
  d.dim = 3;
  d.length = static_cast<uint32_t>(n);
  for (int j = 0; j < n; ++j) {
    const double s = static_cast<double>(j) / (n - 1);
    const double h = s * s * (3 - 2 * s);
    d.time_s.push_back(0.01 * j);
    for (int k = 0; k < 3; ++k) d.positions.push_back(start[k] + h * (end[k] - start[k]) + (k == 2 ? 0.1 * std::sin(3.14159 * h) : 0.0));
  }
  return d;
}

std::vector<RawDemo> good_demos(int count, std::mt19937& rng) {
  std::vector<RawDemo> v;
  for (int i = 0; i < count; ++i) v.push_back(make_demo(i, 80 + 15 * i, rng));
  return v;
}

const Refusal* refusal_of(const Result& r, int32_t index) {
  for (const Refusal& f : r.refused)
    if (f.index == index) return &f;
  return nullptr;
}

}  // namespace

TEST(Preprocessor, UnequalLengthsGoThroughAndMapBackExactly) {
  std::mt19937 rng(11);
  const auto demos = good_demos(5, rng);
  PreprocessorConfig cfg;
  const Result r = process("angle", demos, cfg);
  ASSERT_TRUE(r.ok) << r.summary;
  EXPECT_TRUE(r.refused.empty());
  EXPECT_EQ(r.accepted, (std::vector<int32_t>{0, 1, 2, 3, 4}));
  const TrainingSetMsg& m = r.message;
  EXPECT_EQ(m.dim, 3u);
  EXPECT_EQ(m.lengths, (std::vector<uint32_t>{80, 95, 110, 125, 140}));
  EXPECT_EQ(m.demo_indices, r.accepted);
  size_t total = 0;
  for (uint32_t n : m.lengths) total += n;
  ASSERT_EQ(m.positions.size(), 3 * total);
  ASSERT_EQ(m.velocities.size(), 3 * total);
  ASSERT_EQ(m.time_s.size(), total);
  // target: the mean end point; positions relative to it
  for (int k = 0; k < 3; ++k) {
    double mean = 0;
    for (const RawDemo& d : demos) mean += d.positions[3 * (d.length - 1) + k] / 5.0;
    EXPECT_NEAR(m.target[k], mean, 1e-15);
  }
  EXPECT_NEAR(m.positions[0] + m.target[0], demos[0].positions[0], 1e-15);
  // forward-difference velocity of the first sample, last sample of each demo 0 (learning core convention)
  EXPECT_NEAR(m.velocities[0], (demos[0].positions[3] - demos[0].positions[0]) / 0.01, 1e-9);
  EXPECT_EQ(m.velocities[3 * 79], 0.0);
  bool has_scale = false;
  for (const auto& kv : m.preprocessing) has_scale |= kv.first == "scale" && std::stod(kv.second) == r.training.scale;
  EXPECT_TRUE(has_scale);
  EXPECT_EQ(r.training.size(), static_cast<int>(total));
  // to_demo_set gives the demos in original units with the velocities as recorded
  const pbd::seds::DemoSet s = to_demo_set(m);
  ASSERT_EQ(s.demos.size(), 5u);
  EXPECT_EQ(s.demos[3].pos.cols(), 125);
  for (int j = 0; j < 125; j += 31)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.demos[3].pos(k, j), demos[3].positions[3 * j + k], 1e-14);
  EXPECT_EQ(s.demos[3].vel.cols(), 125);
  EXPECT_EQ(s.demos[3].t.back(), m.time_s[80 + 95 + 110 + 124]);
}

TEST(Preprocessor, BadDemonstrationsAreRefusedByIndexAndTheOthersGoThrough) {
  std::mt19937 rng(12);
  std::vector<RawDemo> demos = good_demos(10, rng);
  demos[1].positions[3 * 7 + 1] = std::numeric_limits<double>::quiet_NaN();
  demos[3].dim = 2;
  demos[3].positions.resize(2 * demos[3].length);
  demos[4] = make_demo(4, 100, rng, 0.2);   // ends 20 cm from the others
  std::swap(demos[6].time_s[40], demos[6].time_s[41]);
  demos[7].positions.pop_back();
  demos[8] = make_demo(8, 2, rng);
  demos[9].units = "mm";
  PreprocessorConfig cfg;
  const Result r = process("angle", demos, cfg);
  ASSERT_TRUE(r.ok) << r.summary;
  EXPECT_EQ(r.accepted, (std::vector<int32_t>{0, 2, 5}));
  ASSERT_EQ(r.refused.size(), 7u);
  struct Want {
    int32_t index;
    Reason reason;
    const char* text;
  };
  const Want want[] = {{1, Reason::NonFinite, "demo 1 of angle refused: non-finite value: position[1] = nan at sample 7"},
                       {3, Reason::WrongDimension, "dim = 2, the dataset's is 3"},
                       {4, Reason::EndsFar, "from the median end of the others > max_end_distance 0.05 m"},
                       {6, Reason::TimeBackwards, "at sample 41"},
                       {7, Reason::BadLayout, "554 position values, 0 velocity values for dim 3"},
                       {8, Reason::TooShort, "2 samples < min_points 3"},
                       {9, Reason::WrongUnits, "units 'mm', the dataset's are 'm'"}};
  for (const Want& w : want) {
    const Refusal* f = refusal_of(r, w.index);
    ASSERT_NE(f, nullptr) << "demo " << w.index;
    EXPECT_EQ(f->reason, w.reason) << f->detail;
    EXPECT_NE(f->detail.find(w.text), std::string::npos) << f->detail;
  }
  EXPECT_EQ(r.message.lengths.size(), 3u);
  EXPECT_NE(r.summary.find("3 demonstration(s) preprocessed, 7 refused"), std::string::npos) << r.summary;
  // the far one did not pull the target: the mean of the accepted ends
  double mean0 = 0;
  for (int i : {0, 2, 5}) mean0 += demos[i].positions[3 * (demos[i].length - 1)] / 3.0;
  EXPECT_NEAR(r.message.target[0], mean0, 1e-15);
  // without the end check the far one goes through
  cfg.max_end_distance = 0;
  const Result all = process("angle", demos, cfg);
  EXPECT_EQ(all.accepted, (std::vector<int32_t>{0, 2, 4, 5}));
}

TEST(Preprocessor, RepeatedTimeStampsAreDroppedNotRefused) {
  std::mt19937 rng(13);
  std::vector<RawDemo> demos = good_demos(3, rng);
  demos[1].time_s[10] = demos[1].time_s[9];
  const Result r = process("angle", demos, PreprocessorConfig{});
  ASSERT_TRUE(r.ok) << r.summary;
  EXPECT_EQ(r.accepted.size(), 3u);
  EXPECT_EQ(r.message.lengths[1], demos[1].length - 1);
}

TEST(Preprocessor, ADemoTheCorePreprocessingRefusesAloneIsRefused) {
  std::mt19937 rng(14);
  std::vector<RawDemo> demos = good_demos(4, rng);
  // demo 2 never moves (it sits at the others' end): trimming still ends cannot work on it
  RawDemo& still = demos[2];
  for (uint32_t j = 0; j < still.length; ++j)
    for (int k = 0; k < 3; ++k) still.positions[3 * j + k] = kTarget[k];
  PreprocessorConfig cfg;
  cfg.options.trim_speed = 0.02;
  const Result r = process("angle", demos, cfg);
  ASSERT_TRUE(r.ok) << r.summary;
  EXPECT_EQ(r.accepted, (std::vector<int32_t>{0, 1, 3}));
  ASSERT_EQ(r.refused.size(), 1u);
  EXPECT_EQ(r.refused[0].reason, Reason::Preprocessing);
  EXPECT_NE(r.refused[0].detail.find("does not move"), std::string::npos) << r.refused[0].detail;
}

TEST(Preprocessor, ResamplingGivesEqualLengthsAndThePeriod) {
  std::mt19937 rng(15);
  PreprocessorConfig cfg;
  cfg.options.resample = pbd::seds::ResampleMode::Time;
  cfg.options.resample_points = 50;
  cfg.options.velocity = pbd::seds::VelocityMethod::SavitzkyGolay;
  const Result r = process("angle", good_demos(3, rng), cfg);
  ASSERT_TRUE(r.ok) << r.summary;
  EXPECT_EQ(r.message.lengths, (std::vector<uint32_t>{50, 50, 50}));
  // durations 0.79, 0.94, 1.09 s over 49 steps
  EXPECT_NEAR(r.message.dt_s, (0.79 + 0.94 + 1.09) / 3 / 49, 1e-12);
}

TEST(Preprocessor, TooFewLeftIsNoTrainingSet) {
  std::mt19937 rng(16);
  std::vector<RawDemo> demos = good_demos(3, rng);
  demos[0].positions[0] = std::numeric_limits<double>::infinity();
  PreprocessorConfig cfg;
  cfg.min_demos = 3;
  const Result r = process("angle", demos, cfg);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.refused.size(), 1u);
  EXPECT_NE(r.summary.find("2 demonstration(s) left of 3 < min_demos 3"), std::string::npos) << r.summary;
  EXPECT_FALSE(process("angle", {}, PreprocessorConfig{}).ok);
}

TEST(Preprocessor, HoldsDemosPerDatasetAndIndex) {
  std::mt19937 rng(17);
  Preprocessor pre{PreprocessorConfig{}};
  for (RawDemo& d : good_demos(3, rng)) pre.add(d);
  RawDemo other = make_demo(0, 60, rng);
  other.dataset = "sshape";
  pre.add(other);
  EXPECT_EQ(pre.size("angle"), 3u);
  EXPECT_EQ(pre.datasets(), (std::vector<std::string>{"angle", "sshape"}));
  RawDemo replaced = make_demo(1, 200, rng);
  pre.add(replaced);   // same index: replaces
  EXPECT_EQ(pre.size("angle"), 3u);
  Result r = pre.process("angle");
  ASSERT_TRUE(r.ok) << r.summary;
  EXPECT_EQ(r.message.lengths[1], 200u);
  EXPECT_TRUE(pre.remove("angle", 0));
  EXPECT_FALSE(pre.remove("angle", 0));
  r = pre.process("angle");
  EXPECT_EQ(r.accepted, (std::vector<int32_t>{1, 2}));
}

TEST(Preprocessor, ConfigErrorsNameFieldValueAndLimit) {
  auto message = [](PreprocessorConfig c) {
    try {
      Preprocessor p(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  PreprocessorConfig c;
  c.min_points = 1;
  EXPECT_EQ(message(c), "preprocessor parameter min_points = 1: must be >= 3");
  c = {};
  c.options.resample = pbd::seds::ResampleMode::ArcLength;
  EXPECT_EQ(message(c), "preprocessor parameter resample_points = 0: must be >= 3 when resampling");
  c = {};
  c.expected_dim = 9;
  EXPECT_EQ(message(c), "preprocessor parameter expected_dim = 9: must be 0 (automatic) or 1..7");
  TrainingSetMsg bad;
  bad.dim = 3;
  bad.lengths = {4};
  bad.demo_indices = {0};
  EXPECT_THROW(to_demo_set(bad), pbd::seds::Error);
}

TEST(Preprocessor, JointInputTrainsOnTheJointPositionsAndRefusesADemoWithoutThem) {
  std::mt19937 rng(5);
  auto demos = good_demos(4, rng);
  // joints: a smooth 6-D path per demo on the same samples (distinct from the TCP positions), all to one end
  for (RawDemo& d : demos) {
    const double off = 0.02 * d.index;
    for (uint32_t j = 0; j < d.length; ++j) {
      const double s = static_cast<double>(j) / (d.length - 1);
      for (int c = 0; c < 6; ++c) d.joints.push_back(-1.0 + 0.3 * c + (1 - s) * (0.4 + off) * (c % 2 ? 1 : -1));
    }
    d.velocities.assign(d.positions.size(), 0.0);   // TCP velocities: not used in joint space
  }
  demos[2].joints.resize(demos[2].joints.size() - 6);   // one sample short
  PreprocessorConfig cfg;
  cfg.input = Input::Joints;
  cfg.max_end_distance = 0.01;   // [rad] here
  const Result r = process("angle", demos, cfg);
  ASSERT_TRUE(r.ok) << r.summary;
  EXPECT_EQ(r.accepted, (std::vector<int32_t>{0, 1, 3}));
  ASSERT_EQ(r.refused.size(), 1u);
  EXPECT_EQ(r.refused[0].index, 2);
  EXPECT_EQ(r.refused[0].reason, Reason::BadLayout);
  EXPECT_NE(r.refused[0].detail.find("input = joints: " + std::to_string(6 * demos[2].length - 6) + " joint values"),
            std::string::npos)
      << r.refused[0].detail;
  const TrainingSetMsg& m = r.message;
  EXPECT_EQ(m.dim, 6u);
  EXPECT_EQ(m.units, "rad");
  EXPECT_EQ(m.frame, kJointFrame);
  ASSERT_EQ(m.target.size(), 6u);
  for (int c = 0; c < 6; ++c) EXPECT_NEAR(m.target[c], -1.0 + 0.3 * c, 1e-9) << c;
  // the trainer's view: the first sample of demo 0 is its first joint sample (trimming keeps the moving start)
  const pbd::seds::DemoSet s = to_demo_set(m);
  ASSERT_EQ(s.demos.size(), 3u);
  EXPECT_EQ(s.dim(), 6);
  EXPECT_EQ(s.units, "rad");
  EXPECT_EQ(s.frame, "joints");
  EXPECT_NEAR(s.demos[0].pos(1, s.demos[0].pos.cols() - 1), demos[0].joints[demos[0].joints.size() - 5], 1e-9);
  bool recorded = false;
  for (const auto& kv : m.preprocessing) recorded |= kv.first == "input" && kv.second == "joints";
  EXPECT_TRUE(recorded);
  // expected_dim other than 6 cannot go with joint input
  cfg.expected_dim = 3;
  EXPECT_THROW(validate(cfg), std::invalid_argument);
  EXPECT_THROW(parse_input("tcp"), std::invalid_argument);
}
