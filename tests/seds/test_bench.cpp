// Tests of bench.hpp: train_motion over the core's preprocessing, model files of a run, the protocols
// (all, split:N/M) and their Markdown/CSV tables. Small generated data only (no ../shared), fast.
#include "pbd/seds/bench.hpp"
#include "pbd/seds/io.hpp"
#include "pbd/seds/metrics.hpp"
#include "pbd/seds/model_io.hpp"
#include "pbd/seds/preprocess.hpp"
#include "pbd/seds/synthetic.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

using namespace pbd::seds;
namespace fs = std::filesystem;

namespace {

// A quick, deterministic training configuration (small K, few iterations; NLopt SLSQP is always built).
TrainConfig quick_config(int k = 2) {
  TrainConfig c;
  c.k = k;
  c.seds.solver = Solver::NloptSlsqp;
  c.seds.stability = StabilityMode::Constraint;
  c.seds.max_iterations = 150;
  c.em_restarts = 1;
  c.seed = 3;
  return c;
}

DemoSet shape_demos(SyntheticShape shape, int n, int points, std::uint64_t seed, double units_scale = 1.0) {
  SyntheticOptions o;
  o.shape = shape;
  o.n_demos = n;
  o.points = points;
  o.seed = seed;
  o.units_scale = units_scale;
  DemoSet d = make_synthetic_demos(o);
  d.name = to_string(shape);
  return d;
}

// A fresh folder under the test's temporary directory.
fs::path fresh_dir(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / ("pbd_test_bench_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

int count_lines_starting_with_letter(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line))
    if (!line.empty() && std::isalpha(static_cast<unsigned char>(line[0]))) ++n;
  return n;
}

}  // namespace

TEST(BenchProtocol, ParsesAllAndSplitAndRejectsTheRest) {
  EXPECT_EQ(parse_protocol("all").train, 0);
  const BenchProtocol p = parse_protocol("split:4/3");
  EXPECT_EQ(p.train, 4);
  EXPECT_EQ(p.test, 3);
  for (const char* bad : {"split:4", "split:0/3", "split:4/0", "split:4/3x", "some", ""}) EXPECT_THROW(parse_protocol(bad), Error) << bad;
  EXPECT_NE(describe(p).find("the first 4 demos"), std::string::npos);
  EXPECT_EQ(parse_bench_dataset("HelloWorld"), BenchDataset::HelloWorld);
  EXPECT_EQ(parse_bench_dataset("lair"), BenchDataset::Lair);
  EXPECT_THROW(parse_bench_dataset("nosuch"), Error);
}

TEST(BenchDefaults, LairGetsShiftAndSavitzkyGolayOthersNothing) {
  BenchOptions o;
  o.dataset = BenchDataset::Lair;
  const PreprocessOptions p = with_dataset_defaults(o).train.preprocess;
  EXPECT_TRUE(p.shift_to_target);
  EXPECT_EQ(p.velocity, VelocityMethod::SavitzkyGolay);
  EXPECT_EQ(p.end_tolerance, 0.0);
  o.dataset = BenchDataset::HelloWorld;
  const PreprocessOptions h = with_dataset_defaults(o).train.preprocess;
  EXPECT_FALSE(h.shift_to_target);
  EXPECT_EQ(h.velocity, VelocityMethod::ForwardDifference);
}

// train_motion must train on exactly what preprocess() makes of the demos, and `prepared` must be
// prepare_demos() of them (so the metrics compare with the velocities the model was fitted to).
TEST(TrainMotion, UsesTheCorePreprocessing) {
  DemoSet demos = shape_demos(SyntheticShape::Angle, 3, 80, 5, 100.0);
  TrainConfig c = quick_config(2);
  c.preprocess.velocity = VelocityMethod::SavitzkyGolay;
  c.preprocess.sg_window = 7;
  c.preprocess.resample = ResampleMode::ArcLength;
  c.preprocess.resample_points = 60;
  const TrainOutcome out = train_motion(demos, c);
  const TrainingSet ts = preprocess(demos, c.preprocess);
  EXPECT_EQ(out.training.preprocessing, ts.preprocessing);
  ASSERT_EQ(out.training.size(), ts.size());
  EXPECT_EQ(out.training.x, ts.x);
  EXPECT_EQ(out.training.xd, ts.xd);
  const DemoSet prep = prepare_demos(demos, c.preprocess);
  ASSERT_EQ(out.prepared.demos.size(), prep.demos.size());
  for (std::size_t i = 0; i < prep.demos.size(); ++i) {
    EXPECT_EQ(out.prepared.demos[i].pos, prep.demos[i].pos);
    EXPECT_EQ(out.prepared.demos[i].vel, prep.demos[i].vel);
  }
  EXPECT_EQ(out.k, 2);
  ASSERT_NE(out.result.status, TrainStatus::Failed) << out.result.message;
  EXPECT_LT(out.result.model.stability_margin, 0.0);
  EXPECT_EQ(out.result.model.name, demos.name);
  // bad options are errors that name the option
  TrainConfig bad = c;
  bad.preprocess.resample_points = 2;
  try {
    train_motion(demos, bad);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("resample_points"), std::string::npos) << e.what();
  }
}

// The model is fitted to the velocities of the training demos, so on a motion it can represent exactly (a linear
// stable system, K = 1) the velocities of the demos must agree in direction: ė ≈ 0 with a small Vrmse,
// whatever the units (here millimetres) and whether the demos come with recorded velocities or not.
TEST(TrainMotion, DirectionErrorIsSmallOnAMotionTheModelCanRepresent) {
  Eigen::MatrixXd starts(2, 3);
  starts << 1.0, -0.8, 0.3, 0.6, 0.9, -1.0;
  DemoSet demos = make_linear_demos(default_stable_matrix(2), 100.0 * starts, 120, 4.0);
  demos.name = "linear";
  demos.units = "mm";
  for (const bool recorded : {true, false}) {
    DemoSet in = demos;
    if (!recorded)
      for (auto& d : in.demos) d.vel.resize(0, 0);
    TrainConfig c = quick_config(1);
    c.seds.max_iterations = 300;
    const TrainOutcome out = train_motion(in, c);
    ASSERT_NE(out.result.status, TrainStatus::Failed) << out.result.message;
    const MetricsReport m = evaluate(out.result.model, out.prepared);
    double speed = 0;
    long n = 0;
    for (const auto& d : out.prepared.demos) {
      speed += d.vel.colwise().squaredNorm().sum();
      n += d.vel.cols();
    }
    speed = std::sqrt(speed / static_cast<double>(n));
    EXPECT_LT(m.mean.direction_error, 0.02) << "recorded velocities: " << recorded;
    EXPECT_LT(m.mean.vrmse, 0.1 * speed) << "recorded velocities: " << recorded;
    // the pooled figure is the core's direction_error over all points
    Eigen::MatrixXd pred(2, n), ref(2, n);
    long c0 = 0;
    const DsEvaluator ev(out.result.model);
    for (const auto& d : out.prepared.demos) {
      pred.middleCols(c0, d.pos.cols()) = ev.velocities(d.pos);
      ref.middleCols(c0, d.pos.cols()) = d.vel;
      c0 += d.pos.cols();
    }
    EXPECT_NEAR(m.mean.direction_error, direction_error(pred, ref), 1e-12);
  }
}

TEST(TrainMotion, PrepareLikeTrainingUsesTheModelsTarget) {
  DemoSet demos = shape_demos(SyntheticShape::CShape, 4, 60, 9);
  for (auto& d : demos.demos) d.pos.colwise() += Eigen::Vector2d(0.5, -0.25);
  TrainConfig c = quick_config(1);
  c.preprocess.shift_to_target = true;
  DemoSet test;
  test.demos.assign(demos.demos.begin() + 3, demos.demos.end());
  test.demos[0].pos.colwise() += Eigen::Vector2d(0.01, 0.02);  // ends a little off the target
  const Eigen::Vector2d target(0.5, -0.25);
  const DemoSet p = prepare_like_training(test, c, target);
  ASSERT_EQ(p.demos.size(), 1u);
  EXPECT_NEAR((p.demos[0].pos.rightCols(1) - target).norm(), 0.0, 1e-12);  // shifted to the given target
  EXPECT_EQ(p.demos[0].vel.cols(), p.demos[0].pos.cols());
}

TEST(ModelFileOfARun, RecordsTrainingInfoAndMetricsAndLoadsBack) {
  DemoSet demos = shape_demos(SyntheticShape::SShape, 2, 70, 4);
  TrainConfig c = quick_config(2);
  c.preprocess.trim_speed = 0.01;
  const TrainOutcome out = train_motion(demos, c);
  ASSERT_NE(out.result.status, TrainStatus::Failed) << out.result.message;
  const MetricsReport m = evaluate(out.result.model, out.prepared);
  const ModelFile f = model_file(out, c, &m, {{"data", "demos.csv"}});
  EXPECT_EQ(f.training.k, 2);
  EXPECT_EQ(f.training.seed, 3u);
  EXPECT_EQ(f.training.objective, "likelihood");
  EXPECT_EQ(f.training.stability, "constraint");
  EXPECT_EQ(f.training.solver, "nlopt:slsqp");
  EXPECT_EQ(f.training.preprocessing, out.training.preprocessing);
  EXPECT_NE(f.training.preprocessing.find("trim="), std::string::npos);
  EXPECT_EQ(f.training.options.at("data"), "demos.csv");
  EXPECT_EQ(f.training.options.count("preprocess_options"), 1u);
  EXPECT_DOUBLE_EQ(f.metrics.at("vrmse"), m.mean.vrmse);
  EXPECT_DOUBLE_EQ(f.metrics.at("direction_error"), m.mean.direction_error);
  const fs::path dir = fresh_dir("model");
  const std::string path = (dir / "m.yaml").string();
  save_model(path, f);
  const ModelFile g = load_model(path);
  EXPECT_EQ(g.training.preprocessing, f.training.preprocessing);
  EXPECT_EQ(g.training.options, f.training.options);
  EXPECT_EQ(g.metrics.at("frechet"), f.metrics.at("frechet"));
  EXPECT_EQ(g.model.A[1], f.model.A[1]);
}

TEST(MetricsTable, HasOneRowPerDemoAndTheOverallRow) {
  DemoSet demos = shape_demos(SyntheticShape::Line, 2, 50, 2);
  const TrainOutcome out = train_motion(demos, quick_config(1));
  ASSERT_NE(out.result.status, TrainStatus::Failed);
  const std::string md = metrics_markdown(evaluate(out.result.model, out.prepared), out.prepared, "m");
  EXPECT_NE(md.find("| 0 |"), std::string::npos);
  EXPECT_NE(md.find("| 1 |"), std::string::npos);
  EXPECT_NE(md.find("**overall**"), std::string::npos);
  EXPECT_NE(md.find("Vrmse [m/s]"), std::string::npos);
}

TEST(RunBench, SplitTrainsOnTheFirstDemosAndTestsOnTheNextOnes) {
  const fs::path dir = fresh_dir("split");
  write_csv((dir / "alpha.csv").string(), shape_demos(SyntheticShape::Angle, 3, 70, 1));
  write_csv((dir / "beta.csv").string(), shape_demos(SyntheticShape::CShape, 3, 70, 2));
  write_csv((dir / "gamma.csv").string(), shape_demos(SyntheticShape::Line, 2, 70, 3));  // too few demos
  BenchOptions o;
  o.dataset = BenchDataset::Csv;
  o.data_dir = dir.string();
  o.protocol = parse_protocol("split:2/1");
  o.train = quick_config(2);
  int calls = 0;
  const BenchReport rep = run_bench(o, [&](int, int n, const BenchRow&) {
    ++calls;
    EXPECT_EQ(n, 3);
  });
  EXPECT_EQ(calls, 3);
  ASSERT_EQ(rep.rows.size(), 3u);
  EXPECT_EQ(rep.rows[0].motion, "alpha");
  for (int i = 0; i < 2; ++i) {
    const BenchRow& r = rep.rows[static_cast<std::size_t>(i)];
    ASSERT_TRUE(r.ok) << r.motion << ": " << r.status;
    EXPECT_EQ(r.n_train, 2);
    EXPECT_EQ(r.n_test, 1);
    EXPECT_EQ(r.k, 2);
    EXPECT_EQ(r.solver, "nlopt:slsqp");
    EXPECT_LT(r.stability_margin, 0.0);
    EXPECT_EQ(r.train.points, 140);  // two demos of 70
    EXPECT_EQ(r.test.points, 70);
    EXPECT_NE(r.train.vrmse, r.test.vrmse);
  }
  EXPECT_FALSE(rep.rows[2].ok);
  EXPECT_EQ(rep.rows[2].status.rfind("skipped", 0), 0u) << rep.rows[2].status;

  // the test figures are evaluate() on the third demo, prepared like the training ones
  {
    DemoSet all = read_csv((dir / "alpha.csv").string());
    DemoSet train = all, test = all;
    train.demos.resize(2);
    test.demos.erase(test.demos.begin(), test.demos.begin() + 2);
    const TrainOutcome out = train_motion(train, o.train);
    const MetricsReport m = evaluate(out.result.model, prepare_like_training(test, o.train, out.result.model.target));
    EXPECT_DOUBLE_EQ(rep.rows[0].test.vrmse, m.mean.vrmse);
    EXPECT_DOUBLE_EQ(rep.rows[0].test.direction_error, m.mean.direction_error);
    EXPECT_DOUBLE_EQ(rep.rows[0].test.frechet, m.mean.frechet);
  }

  // the time is split into its parts: EM initialisation and the SEDS optimiser, both inside the total
  for (int i = 0; i < 2; ++i) {
    const BenchRow& r = rep.rows[static_cast<std::size_t>(i)];
    EXPECT_GT(r.em_seconds, 0.0);
    EXPECT_GT(r.seds_seconds, 0.0);
    EXPECT_LE(r.em_seconds + r.seds_seconds, r.seconds);
  }
  const std::string md = bench_markdown(rep);
  // every column of the CSV's figures is in the Markdown table too: per-dimension RMSE, EM and SEDS time
  for (const char* col : {"| Vrmse/dim train | Vrmse/dim test |", "| EM [s] | SEDS [s] | total [s] |"})
    EXPECT_NE(md.find(col), std::string::npos) << col << "\n" << md;
  {
    const std::string alpha = md.substr(md.find("| alpha |"));
    char buf[32];
    std::snprintf(buf, sizeof buf, "| %.4g |", rep.rows[0].test.vrmse_per_dim);
    const std::string cell = buf;
    EXPECT_NE(alpha.substr(0, alpha.find('\n')).find(cell), std::string::npos) << cell << " in " << alpha.substr(0, alpha.find('\n'));
  }
  EXPECT_NE(md.find("protocol split:2/1"), std::string::npos);
  EXPECT_NE(md.find("the first 2 demos of each motion train the model, the next 1 evaluate it"), std::string::npos);
  EXPECT_NE(md.find("Vrmse train | Vrmse test"), std::string::npos);
  EXPECT_NE(md.find("| alpha |"), std::string::npos);
  EXPECT_NE(md.find("| gamma |"), std::string::npos);
  EXPECT_NE(md.find("**overall (mean of 2)**"), std::string::npos);
  EXPECT_NE(md.find("Preprocessing: velocities by forward differences"), std::string::npos);
  const std::string csv = bench_csv(rep);
  EXPECT_EQ(csv.rfind("# ", 0), 0u);
  EXPECT_EQ(count_lines_starting_with_letter(csv), 5);  // header, 3 motions, overall
  EXPECT_NE(csv.find("\nalpha,m,2,2,1,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",em_seconds,seds_seconds,seconds,"), std::string::npos) << csv;
}

TEST(RunBench, AllEvaluatesOnTheTrainingDemosAndReportsBadFilesInTheRow) {
  const fs::path dir = fresh_dir("all");
  write_csv((dir / "line.csv").string(), shape_demos(SyntheticShape::Line, 2, 60, 1));
  {
    std::ofstream f(dir / "broken.csv");
    f << "demo,t,x,y\n0,0,1,1\n0,0.1,1,oops\n0,0.2,0,0\n";
  }
  BenchOptions o;
  o.data_dir = dir.string();
  o.train = quick_config(1);
  const BenchReport rep = run_bench(o);
  ASSERT_EQ(rep.rows.size(), 2u);
  EXPECT_EQ(rep.rows[0].motion, "broken");
  EXPECT_FALSE(rep.rows[0].ok);
  EXPECT_NE(rep.rows[0].status.find("broken.csv"), std::string::npos) << rep.rows[0].status;
  ASSERT_TRUE(rep.rows[1].ok) << rep.rows[1].status;
  EXPECT_EQ(rep.rows[1].n_test, rep.rows[1].n_train);
  EXPECT_DOUBLE_EQ(rep.rows[1].train.vrmse, rep.rows[1].test.vrmse);
  const std::string md = bench_markdown(rep);
  EXPECT_EQ(md.find("Vrmse test"), std::string::npos);
  EXPECT_NE(md.find("all demos of each motion train the model"), std::string::npos);
  // a missing motion is an error naming it
  o.shapes = {"nosuch"};
  EXPECT_THROW(bench_motions(o), Error);
}

// The shaping a trained model gets follows the demonstrations: speed limit from the fastest demo's 99th-percentile
// speed, speed floor from the median duration and start distance; the trained model carries it.
TEST(TrainMotion, ShapingFollowsTheDemonstrations) {
  Eigen::MatrixXd starts(2, 3);
  starts << 1.0, -0.8, 0.3, 0.6, 0.9, -1.0;
  DemoSet demos = make_linear_demos(default_stable_matrix(2), 100.0 * starts, 101, 4.0);
  demos.units = "mm";
  const Eigen::Vector2d target = Eigen::Vector2d::Zero();
  double v_ref = 0;
  std::vector<double> r0;
  for (const auto& d : demos.demos) {
    std::vector<double> sp;
    for (Eigen::Index j = 0; j < d.vel.cols(); ++j) sp.push_back(d.vel.col(j).norm());
    std::sort(sp.begin(), sp.end());
    v_ref = std::max(v_ref, sp[99]);  // floor(0.99 · 100)
    r0.push_back(d.pos.col(0).norm());
  }
  std::sort(r0.begin(), r0.end());
  ShapingConfig c;
  c.max_speed_factor = 2.0;
  c.onset_factor = 1.25;
  c.min_rate_factor = 6.0;
  c.rate_radius_factor = 0.25;
  c.approach_rate_factor = 0.5;
  const VelocityShaping s = default_shaping(demos, target, Eigen::MatrixXd(), c);
  EXPECT_NEAR(s.max_speed, 2.0 * v_ref, 1e-12);
  EXPECT_NEAR(s.speed_onset, 1.25 * v_ref, 1e-12);
  EXPECT_NEAR(s.min_rate, 6.0 / 4.0, 1e-12);  // every demo lasts 4 s: the lower quartile too
  EXPECT_NEAR(s.rate_radius, 0.25 * r0[1], 1e-12);
  EXPECT_NEAR(s.approach_rate, 0.5 / 4.0, 1e-12);
  // demos of different durations (4, 6, 8 s): T_ref is their lower quartile, 5 s
  {
    DemoSet longer = demos;
    for (std::size_t i = 0; i < longer.demos.size(); ++i)
      for (double& t : longer.demos[i].t) t *= 1.0 + 0.5 * static_cast<double>(i);
    EXPECT_NEAR(default_shaping(longer, target, Eigen::MatrixXd(), c).min_rate, 6.0 / 5.0, 1e-12);
  }
  // switched off part by part
  c.max_speed_factor = 0;
  c.min_rate_factor = 0;
  c.approach_rate_factor = 0;
  EXPECT_EQ(default_shaping(demos, target, Eigen::MatrixXd(), c), VelocityShaping{});
  // bad factors are errors naming them, before any training
  TrainConfig bad = quick_config(1);
  bad.shaping.onset_factor = 3.0;  // above max_speed_factor
  try {
    train_motion(demos, bad);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("onset_factor"), std::string::npos) << e.what();
  }
  // the trained model carries the default shaping
  const TrainOutcome out = train_motion(demos, quick_config(1));
  ASSERT_NE(out.result.status, TrainStatus::Failed) << out.result.message;
  EXPECT_EQ(out.result.model.shaping, default_shaping(out.prepared, out.result.model.target, out.result.model.P, ShapingConfig{}));
  EXPECT_GT(out.result.model.shaping.max_speed, 0.0);
  EXPECT_GT(out.result.model.shaping.min_rate, 0.0);
}

// K by cross-validation over demos: a motion the linear model (K = 1) represents exactly gets K = 1 (parsimony: the
// smallest K within tolerance), a corner (angle) needs more; the chosen fit is the one returned (equal to training
// that K directly, not a refit with other settings); the result does not depend on the number of threads.
TEST(TrainMotion, CrossValidationChoosesKOnHeldOutDemosAndReturnsTheChosenFit) {
  Eigen::MatrixXd starts(2, 4);
  starts << 1.0, -0.8, 0.3, 0.9, 0.6, 0.9, -1.0, -0.4;
  DemoSet linear = make_linear_demos(default_stable_matrix(2), starts, 60, 4.0);
  linear.name = "linear";
  TrainConfig c = quick_config(0);
  c.k_max = 3;
  c.threads = 2;
  const TrainOutcome lin = train_motion(linear, c);
  ASSERT_EQ(lin.selection.candidates.size(), 3u);
  EXPECT_EQ(lin.selection.method, Selection::CrossValidation);
  EXPECT_EQ(lin.selection.folds, 4);  // one demo held out per fold
  EXPECT_EQ(lin.k, 1) << selection_line(lin.selection);
  const DemoSet angle = shape_demos(SyntheticShape::Angle, 4, 70, 8);
  const TrainOutcome ang = train_motion(angle, c);
  EXPECT_GE(ang.k, 2) << selection_line(ang.selection);
  const Candidate& one = ang.selection.candidates[0];
  const Candidate& chosen = ang.selection.candidates[static_cast<std::size_t>(ang.selection.chosen)];
  EXPECT_GT(one.heldout_vrmse, 1.1 * chosen.heldout_vrmse) << selection_line(ang.selection);
  for (const Candidate& cd : ang.selection.candidates) {
    EXPECT_TRUE(cd.ok) << cd.status;
    EXPECT_GT(cd.heldout_vrmse, 0.0);
    EXPECT_GT(cd.heldout_sea, 0.0);
    EXPECT_EQ(cd.criterion, cd.heldout_vrmse);
  }
  // the returned model is the chosen candidate's full fit
  EXPECT_EQ(ang.result.final_cost, chosen.train_cost);
  TrainConfig fixed = c;
  fixed.k = ang.k;
  const TrainOutcome direct = train_motion(angle, fixed);
  EXPECT_EQ(direct.result.final_cost, ang.result.final_cost);
  EXPECT_EQ(direct.result.model.A[0], ang.result.model.A[0]);
  // deterministic whatever the threads
  c.threads = 1;
  const TrainOutcome serial = train_motion(angle, c);
  EXPECT_EQ(serial.k, ang.k);
  ASSERT_EQ(serial.selection.candidates.size(), ang.selection.candidates.size());
  for (std::size_t i = 0; i < serial.selection.candidates.size(); ++i)
    EXPECT_EQ(serial.selection.candidates[i].heldout_vrmse, ang.selection.candidates[i].heldout_vrmse);
  EXPECT_EQ(serial.result.model.A[0], ang.result.model.A[0]);
  // the curve as a table
  const std::string md = selection_markdown(ang.selection, "m");
  EXPECT_NE(md.find("cross-validation over 4 folds"), std::string::npos) << md;
  EXPECT_NE(md.find("| constraint | " + std::to_string(ang.k) + " ◀ |"), std::string::npos) << md;
}

// Stability modes compete too; one demo cannot be cross-validated: BIC instead, and the curve says so.
TEST(TrainMotion, SelectionAcrossStabilityModesAndOneDemoFallsBackToBic) {
  const DemoSet angle = shape_demos(SyntheticShape::Angle, 3, 60, 8);
  TrainConfig c = quick_config(0);
  c.k_max = 2;
  c.stability_candidates = {StabilityMode::Constraint, StabilityMode::Lyapunov};
  const TrainOutcome out = train_motion(angle, c);
  ASSERT_EQ(out.selection.candidates.size(), 4u);
  EXPECT_EQ(out.selection.candidates[0].stability, StabilityMode::Constraint);
  EXPECT_EQ(out.selection.candidates[3].stability, StabilityMode::Lyapunov);
  const Candidate& ch = out.selection.candidates[static_cast<std::size_t>(out.selection.chosen)];
  EXPECT_EQ(out.result.model.stability, ch.stability);
  for (const Candidate& cd : out.selection.candidates) {
    if (cd.ok) {
      EXPECT_LE(ch.criterion, cd.criterion * (1 + c.selection_tolerance)) << selection_line(out.selection);
    }
  }
  DemoSet one = angle;
  one.demos.resize(1);
  const TrainOutcome b = train_motion(one, c);
  EXPECT_EQ(b.selection.method, Selection::Bic);
  EXPECT_NE(b.selection.note.find("1 demo"), std::string::npos) << b.selection.note;
  EXPECT_EQ(b.selection.candidates.size(), 2u);  // one mode only
  ASSERT_NE(b.result.status, TrainStatus::Failed) << b.result.message;
}

namespace {

using namespace pbd::seds;

// Item 3 of the learning-core issue, end to end: demos that end slowly (ẋ = A x with a slow axis, rate 0.3/s, 4 s
// long) give a model that, as learned, leaves reproductions from the demos' starts up to ~9 % of the way short after twice
// the duration (not all of them: the fitted rate is not exactly 0.3); the default shaping (speed floor) makes every one of them arrive within max(1 mm, 1 % of the path)
// in 2 T, with the velocity error on the demos hardly changed.
TEST(TrainMotion, DefaultShapingMakesEveryReproductionArriveWithinTwiceTheDuration) {
  Eigen::Matrix2d A;
  A << -0.3, 0.0, 0.0, -3.0;
  Eigen::MatrixXd starts(2, 3);
  starts << 100.0, 90.0, 110.0, 20.0, -25.0, 5.0;
  DemoSet demos = make_linear_demos(A, starts, 201, 4.0);
  demos.units = "mm";
  TrainConfig c;
  c.k = 1;
  c.threads = 1;
  TrainConfig raw = c;
  raw.shaping.max_speed_factor = 0.0;
  raw.shaping.min_rate_factor = 0.0;
  raw.shaping.arrival_horizon = 0.0;
  const TrainOutcome shaped = train_motion(demos, c), learned = train_motion(demos, raw);
  ASSERT_NE(shaped.result.status, TrainStatus::Failed) << shaped.result.message;
  ASSERT_NE(learned.result.status, TrainStatus::Failed) << learned.result.message;
  const MetricsReport with = evaluate(shaped.result.model, shaped.prepared),
                      without = evaluate(learned.result.model, learned.prepared);
  EXPECT_LT(without.reached, 3) << "the learned field alone should leave some short (worst t/T " << without.mean.reach_ratio
                                << ")";
  EXPECT_EQ(with.reached, 3) << "worst t/T " << with.mean.reach_ratio;
  EXPECT_LE(with.mean.reach_ratio, 2.0);
  EXPECT_LT(with.mean.vrmse, 1.5 * without.mean.vrmse + 1.0);  // mm/s; the demos move at up to ~30 mm/s
  // This motion needs no more than the default speed floor: the arrival calibration checked and left it alone.
  EXPECT_EQ(shaped.arrival.demos, 3);
  EXPECT_EQ(shaped.arrival.reached_before, 3);
  EXPECT_FALSE(shaped.arrival.raised);
  EXPECT_EQ(learned.arrival.demos, 0) << "arrival_horizon 0 switches the calibration off";
}

// A straight demo from (x0, 0) to the origin in `duration` seconds, `n` samples, m.
Demo straight_demo(double x0, double duration, int n) {
  Demo d;
  d.pos.resize(2, n);
  d.vel.resize(2, n);
  for (int j = 0; j < n; ++j) {
    const double s = static_cast<double>(j) / (n - 1);
    d.t.push_back(s * duration);
    d.pos.col(j) << x0 * (1.0 - s), 0.0;
    d.vel.col(j) << -x0 / duration, 0.0;
  }
  return d;
}

// One linear component ẋ = A x (normalised = original: target 0, scale 1).
DsModel linear_model(const Eigen::Matrix2d& A) {
  DsModel m;
  m.name = "linear";
  m.d = 2;
  m.priors = Eigen::VectorXd::Ones(1);
  m.mu = Eigen::MatrixXd::Zero(2, 1);
  m.sigma = {Eigen::MatrixXd::Identity(2, 2)};
  m.A = {A};
  m.P = Eigen::MatrixXd::Identity(2, 2);
  m.target = Eigen::VectorXd::Zero(2);
  m.units = "m";
  return m;
}

// Item 3 (every reproduction arrives in bounded time) where the default speed floor is not enough: a stable field that
// spirals in at radial rate 0.05/s (100 s to 1 % of the way) from a 1 s demo. The calibration raises the shaping to
// what makes the demo's reproduction arrive within 2 T and no further (10 % less approach rate does not arrive);
// a field that arrives by itself is left as it is; bad factors are named.
TEST(ArrivalCalibration, RaisesTheShapingJustEnoughForEveryTrainingDemoToArrive) {
  DemoSet demos;
  demos.name = "spiral";
  demos.units = "m";
  demos.demos = {straight_demo(1.0, 1.0, 101)};
  Eigen::Matrix2d spiral;
  spiral << -0.05, -2.0, 2.0, -0.05;
  const ShapingConfig cfg;
  DsModel m = linear_model(spiral);
  m.shaping = default_shaping(demos, m.target, m.P, cfg);
  const VelocityShaping configured = m.shaping;
  ASSERT_GT(configured.min_rate, 0.0);
  EXPECT_EQ(evaluate(m, demos).reached, 0) << "the default shaping alone should leave it short";

  ShapingConfig off = cfg;
  off.arrival_horizon = 0.0;
  DsModel untouched = m;
  EXPECT_EQ(calibrate_arrival(untouched, demos, off).demos, 0);
  EXPECT_EQ(untouched.shaping, configured);

  const ArrivalCalibration a = calibrate_arrival(m, demos, cfg);
  EXPECT_EQ(a.demos, 1);
  EXPECT_EQ(a.reached_before, 0);
  EXPECT_EQ(a.reached, 1);
  EXPECT_TRUE(a.raised);
  EXPECT_NE(a.note().find("1/1"), std::string::npos) << a.note();
  ASSERT_GT(m.shaping.approach_rate, 0.0) << "a speed floor cannot hurry a flow that circles: the approach term must";
  EXPECT_NEAR(m.shaping.approach_rate, a.approach_factor, 1e-12);  // T_ref = 1 s
  EXPECT_NEAR(m.shaping.min_rate, a.floor_factor, 1e-12);
  EXPECT_EQ(m.shaping.max_speed, configured.max_speed);
  const MetricsReport after = evaluate(m, demos);
  EXPECT_EQ(after.reached, 1);
  EXPECT_LE(after.mean.reach_ratio, 2.0);
  DsModel less = m;
  less.shaping.approach_rate *= 0.9;
  EXPECT_EQ(evaluate(less, demos).reached, 0) << "the calibration should stop at the smallest rate that arrives";
  // ln(100)/2 s ≈ 2.3/s reaches 1 % in 2 T wherever the approach term acts in full; its smooth onset and the speed
  // limit (1.5 × the demo's speed) take a little of that away, so the rate found is of that order, not a multiple.
  EXPECT_LT(m.shaping.approach_rate, 4.0);

  DsModel fast = linear_model(-3.0 * Eigen::Matrix2d::Identity());
  fast.shaping = default_shaping(demos, fast.target, fast.P, cfg);
  const VelocityShaping fast_shaping = fast.shaping;
  const ArrivalCalibration b = calibrate_arrival(fast, demos, cfg);
  EXPECT_EQ(b.reached_before, 1);
  EXPECT_FALSE(b.raised);
  EXPECT_EQ(fast.shaping, fast_shaping);

  for (const auto& [field, value] : std::vector<std::pair<std::string, double>>{
           {"arrival_horizon", -1.0}, {"max_floor_multiple", 0.5}, {"fragment_fraction", 1.0}, {"approach_min_factor", 0.0}}) {
    ShapingConfig bad = cfg;
    if (field == "arrival_horizon") bad.arrival_horizon = value;
    if (field == "max_floor_multiple") bad.max_floor_multiple = value;
    if (field == "fragment_fraction") bad.fragment_fraction = value;
    if (field == "approach_min_factor") bad.approach_min_factor = value;
    DsModel x = linear_model(spiral);
    try {
      calibrate_arrival(x, demos, bad);
      ADD_FAILURE() << field << " = " << value << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

// A fragment (a demo much shorter than the others) is held to 2 T_ref, not to twice its own 0.2 s:
// otherwise it alone sets a far higher approach rate for the whole motion.
TEST(ArrivalCalibration, AFragmentIsHeldToTheReferenceDurationNotItsOwn) {
  DemoSet demos;
  demos.name = "spiral";
  demos.units = "m";
  demos.demos = {straight_demo(1.0, 1.0, 101), straight_demo(1.0, 1.0, 101), straight_demo(1.0, 1.0, 101),
                 straight_demo(0.2, 0.2, 21)};
  Eigen::Matrix2d spiral;
  spiral << -0.05, -2.0, 2.0, -0.05;
  ShapingConfig with_fragments = ShapingConfig{};
  with_fragments.fragment_fraction = 0.0;  // every demo held to its own duration
  DsModel a = linear_model(spiral), b = a;
  a.shaping = b.shaping = default_shaping(demos, a.target, a.P, ShapingConfig{});
  const ArrivalCalibration ca = calibrate_arrival(a, demos, ShapingConfig{});
  const ArrivalCalibration cb = calibrate_arrival(b, demos, with_fragments);
  EXPECT_EQ(ca.reached, 4);
  EXPECT_EQ(cb.reached, 4);
  EXPECT_GT(cb.approach_factor + cb.floor_factor, 2.0 * (ca.approach_factor + ca.floor_factor))
      << "own-duration horizon: approach " << cb.approach_factor << ", floor " << cb.floor_factor
      << "; reference-duration horizon: approach " << ca.approach_factor << ", floor " << ca.floor_factor;
}

}  // namespace
