// Tests of YAML model files.
#include "pbd/seds/ds.hpp"
#include "pbd/seds/model_io.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <random>

using namespace pbd::seds;

namespace {
ModelFile sample(int d, int K) {
  std::mt19937_64 rng(42 + d);
  std::normal_distribution<double> n(0.0, 1.0);
  ModelFile f;
  DsModel& m = f.model;
  m.name = "Angle";
  m.d = d;
  m.priors.resize(K);
  m.mu.resize(d, K);
  for (int k = 0; k < K; ++k) {
    m.priors(k) = 0.1 + std::abs(n(rng));
    for (int i = 0; i < d; ++i) m.mu(i, k) = n(rng) / 3.0;
    Eigen::MatrixXd L(d, d), M(d, d);
    for (int i = 0; i < d * d; ++i) { L(i) = n(rng) / 7.0; M(i) = n(rng) / 3.0; }
    m.sigma.push_back(L * L.transpose() + 0.01 * Eigen::MatrixXd::Identity(d, d));
    m.A.push_back(-M * M.transpose() - 0.1 * Eigen::MatrixXd::Identity(d, d));
  }
  m.priors /= m.priors.sum();
  m.P = Eigen::MatrixXd::Identity(d, d);
  m.target = Eigen::VectorXd::Constant(d, 1.0 / 3.0);
  m.scale = 123.456789012345678;
  m.units = "mm";
  m.frame = "base";
  m.objective = Objective::Mse;
  m.stability = StabilityMode::Lyapunov;
  m.solver = "nlopt:slsqp";
  m.stability_margin = stability_margin(m);
  m.shaping.min_rate = 0.75;
  m.shaping.rate_radius = 0.125 / 3.0;
  m.shaping.max_speed = 2.5;
  m.shaping.speed_onset = 1.0 / 7.0;
  m.shaping.approach_rate = 0.3;
  f.training.k = K;
  f.training.seed = 18446744073709551615ull;
  f.training.objective = "mse";
  f.training.solver = "nlopt:slsqp";
  f.training.preprocessing = "velocity=forward-difference; target=mean-end [0, 0] mm: \"quoted\"";
  f.training.options = {{"max_iter", "500"}, {"tol", "1e-8"}};
  f.metrics = {{"vrmse", 8.125}, {"time_to_converge", HUGE_VAL}};
  return f;
}
}  // namespace

TEST(ModelIo, RoundTripBitForBit) {
  for (int d : {1, 2, 3, 7}) {
    const ModelFile f = sample(d, 3);
    const std::string text = format_model(f);
    EXPECT_NE(text.find("format: pbdds-ds-model"), std::string::npos);
    EXPECT_NE(text.find("version: 2"), std::string::npos);
    const ModelFile g = parse_model(text, "m.yaml");
    EXPECT_EQ(g.model.priors, f.model.priors);
    EXPECT_EQ(g.model.mu, f.model.mu);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(g.model.sigma[k], f.model.sigma[k]);
      EXPECT_EQ(g.model.A[k], f.model.A[k]);
    }
    EXPECT_EQ(g.model.target, f.model.target);
    EXPECT_EQ(g.model.scale, f.model.scale);
    EXPECT_EQ(g.model.P, f.model.P);
    EXPECT_EQ(g.model.stability_margin, f.model.stability_margin);
    EXPECT_EQ(g.model.shaping, f.model.shaping);
    EXPECT_EQ(g.model.objective, Objective::Mse);
    EXPECT_EQ(g.model.stability, StabilityMode::Lyapunov);
    EXPECT_EQ(g.model.units, "mm");
    EXPECT_EQ(g.model.name, "Angle");
    EXPECT_EQ(g.model.solver, "nlopt:slsqp");
    EXPECT_EQ(g.training.seed, f.training.seed);
    EXPECT_EQ(g.training.preprocessing, f.training.preprocessing);
    EXPECT_EQ(g.training.options, f.training.options);
    EXPECT_EQ(g.metrics.at("vrmse"), 8.125);
    EXPECT_TRUE(std::isinf(g.metrics.at("time_to_converge")));
    // f(x) identical bit for bit
    const DsEvaluator a(f.model), b(g.model);
    std::mt19937_64 rng(d);
    std::normal_distribution<double> n(0.0, 100.0);
    for (int t = 0; t < 20; ++t) {
      Eigen::VectorXd x(d);
      for (int i = 0; i < d; ++i) x(i) = n(rng);
      EXPECT_EQ(a(x), b(x));
    }
    EXPECT_EQ(format_model(g), text);
  }
}

TEST(ModelIo, FileSaveLoad) {
  const auto path = std::filesystem::temp_directory_path() / ("pbd_model_io_" + std::to_string(::getpid()) + ".yaml");
  const ModelFile f = sample(2, 2);
  save_model(path.string(), f);
  const ModelFile g = load_model(path.string());
  EXPECT_EQ(g.model.A[1], f.model.A[1]);
  std::filesystem::remove(path);
  EXPECT_THROW(load_model(path.string()), Error);
}

TEST(ModelIo, ErrorsNameFileLineAndKey) {
  const std::string text = format_model(sample(2, 2));
  auto err = [](const std::string& t) {
    try {
      parse_model(t, "m.yaml");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // wrong format
  std::string t = text;
  t.replace(t.find("pbdds-ds-model"), 14, "something-else");
  std::string e = err(t);
  EXPECT_NE(e.find("m.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("'format'"), std::string::npos) << e;
  // wrong version
  t = text;
  t.replace(t.find("version: 2"), 10, "version: 3");
  e = err(t);
  EXPECT_NE(e.find("m.yaml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("version"), std::string::npos) << e;
  // non-numeric entry inside a component's A
  t = text;
  const size_t a = t.find("A:", t.find("components"));
  const size_t br = t.find('[', t.find('[', a) + 1);
  t.replace(br + 1, 1, "x");
  e = err(t);
  EXPECT_NE(e.find("components[0].A"), std::string::npos) << e;
  EXPECT_NE(e.find("m.yaml:"), std::string::npos) << e;
  const int line = static_cast<int>(std::count(t.begin(), t.begin() + static_cast<long>(br), '\n')) + 1;
  EXPECT_NE(e.find("m.yaml:" + std::to_string(line)), std::string::npos) << e << " expected line " << line;
  // missing key
  t = text;
  const size_t s = t.find("scale:");
  t.erase(s, t.find('\n', s) - s + 1);
  e = err(t);
  EXPECT_NE(e.find("'scale'"), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
  // wrong target size
  t = text;
  const size_t tg = t.find("target: [");
  t.insert(t.find(']', tg), ", 4");
  e = err(t);
  EXPECT_NE(e.find("'target'"), std::string::npos) << e;
  // syntax error
  e = err("format: [unclosed\n");
  EXPECT_NE(e.find("m.yaml:"), std::string::npos) << e;
  EXPECT_NE(err("").find("m.yaml"), std::string::npos);
}

// The stored stability margin is never trusted: a hand-edited file whose A_k is unstable is refused with an error
// naming the file, the component and its eigenvalue; a stable one loads with the margin recomputed from A_k.
TEST(ModelIo, LoadReverifiesStabilityInsteadOfTrustingTheStoredMargin) {
  const ModelFile f = sample(2, 3);
  YAML::Node root = YAML::Load(format_model(f));
  root["stability_margin"] = "-0.5";  // the lie a hand edit leaves behind
  YAML::Node A = root["components"][1]["A"];
  A[0][0] = "0.3";  // λmax(A + Aᵀ) > 0 now
  A[0][1] = "0";
  A[1][0] = "0";
  A[1][1] = "-1";
  const std::string edited = YAML::Dump(root);
  try {
    parse_model(edited, "edited.yaml");
    FAIL() << "an unstable model loaded";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("edited.yaml:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("components[1].A"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not stable"), std::string::npos) << msg;
    EXPECT_NE(msg.find("0.6"), std::string::npos) << msg;  // λmax(A + Aᵀ) = 2 · 0.3
  }
  // A stable edit loads, with the margin of the matrices, not the stored one.
  A[0][0] = "-0.05";  // λmax(A + Aᵀ) = −0.1; every other component has ≤ −0.2 (A = −MMᵀ − 0.1 I)
  const ModelFile g = parse_model(YAML::Dump(root), "edited.yaml");
  EXPECT_NEAR(g.model.stability_margin, -0.1, 1e-12);
  EXPECT_EQ(g.model.stability_margin, stability_margin(g.model));
  root["stability_margin"] = "-123";
  EXPECT_EQ(parse_model(YAML::Dump(root), "edited.yaml").model.stability_margin, stability_margin(g.model));
  // An unstable model is not written either.
  ModelFile u = f;
  u.model.A[0] = Eigen::Matrix2d::Identity();
  EXPECT_THROW(format_model(u), Error);
}

// Version rules (model_io.hpp): a version-1 file (no shaping) still loads, with the learned field executed as is;
// a version-1 file cannot carry a version-2 key; a bad shaping is refused naming the key.
TEST(ModelIo, Version1FilesLoadWithoutShaping) {
  const std::string v2 = format_model(sample(2, 2));
  std::string v1 = v2;
  v1.replace(v1.find("version: 2"), 10, "version: 1");
  const size_t a = v1.find("shaping:");
  ASSERT_NE(a, std::string::npos);
  const size_t b = v1.find("training:", a);
  const std::string shaping_block = v1.substr(a, b - a);
  v1.erase(a, b - a);
  const ModelFile g = parse_model(v1, "old.yaml");
  EXPECT_EQ(g.model.shaping, VelocityShaping{});
  EXPECT_EQ(g.model.A[1], sample(2, 2).model.A[1]);
  // a version-1 file with a version-2 key
  std::string mixed = v1;
  mixed.insert(mixed.find("training:"), shaping_block);
  auto err = [](const std::string& t) {
    try {
      parse_model(t, "m.yaml");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::string e = err(mixed);
  EXPECT_NE(e.find("'shaping'"), std::string::npos) << e;
  EXPECT_NE(e.find("version 1"), std::string::npos) << e;
  // an invalid shaping: onset above the limit
  std::string bad = v2;
  bad.replace(bad.find("speed_onset: "), 13, "speed_onset: 9");
  e = err(bad);
  EXPECT_NE(e.find("speed_onset"), std::string::npos) << e;
  EXPECT_NE(e.find("m.yaml:"), std::string::npos) << e;
  // an unknown key in the shaping
  bad = v2;
  bad.replace(bad.find("max_speed:"), 10, "top_speed:");
  e = err(bad);
  EXPECT_NE(e.find("shaping.top_speed"), std::string::npos) << e;
}
