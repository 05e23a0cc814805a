// The runner (issue 12 item 2): every cell in a worker process, results kept per cell, resumed without
// recomputation, the same figures whatever the number of workers, a failing cell (bad data, a crashing worker)
// recorded with its reason while the rest finish, and a killed `pbd experiment run` (SIGKILL) that continues.
// A small synthetic experiment (and a CSV folder written by the test); no /work/shared data.
#include "pbd/experiment/runner.hpp"
#include "pbd/seds/io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <sys/wait.h>

namespace fs = std::filesystem;
using namespace pbd::experiment;

namespace {

const char* kTiny = R"(name: tiny
datasets:
  - kind: synthetic
    shapes: [sshape, line]
    demos: 3
    points: 60
    seed: 5
protocol: split 2/1
train: { k: 2, max_iterations: 60 }
grid:
  solver: [slsqp, lbfgs]
  stability: [parametrised]
  seed: [1, 2]
run: { threads_per_cell: 1 }
)";

struct TempDir {
  fs::path path;
  TempDir() {
    std::mt19937_64 g(std::random_device{}());
    path = fs::temp_directory_path() / ("pbd_experiment_run_" + std::to_string(g()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

/// The figures that do not depend on time: every metric but seconds.
std::map<std::string, double> figures(const CellResult& r) {
  auto m = r.metrics;
  m.erase("seconds");
  return m;
}

void expect_same_figures(const std::vector<CellResult>& a, const std::vector<CellResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE("cell " + std::to_string(a[i].index));
    EXPECT_EQ(a[i].hash, b[i].hash);
    EXPECT_EQ(a[i].status, b[i].status);
    const auto fa = figures(a[i]), fb = figures(b[i]);
    ASSERT_EQ(fa.size(), fb.size());
    for (const auto& [k, v] : fa) {
      if (std::isnan(v)) EXPECT_TRUE(std::isnan(fb.at(k))) << k;
      else EXPECT_EQ(v, fb.at(k)) << k;  // bit for bit: the JSON keeps 17 digits
    }
  }
}

int run_pbd(const std::string& args, const std::string& env = "") {
  const std::string cmd = env + (env.empty() ? "" : " ") + std::string(PBD_CLI) + " " + args + " >/dev/null 2>&1";
  return std::system(cmd.c_str());
}

}  // namespace

TEST(ExperimentRun, EveryCellRunsInAWorkerAndIsNotRecomputedWhenResumed) {
  TempDir dir;
  const Experiment e = parse_experiment(kTiny, "tiny.yaml");
  ASSERT_EQ(e.cells.size(), 8u);
  RunOptions o;
  o.out_dir = dir.path.string();
  o.workers = 2;
  int computed = 0, max_running = 0;
  o.after_record = [&](int n) { computed = n; };
  o.on_progress = [&](const RunProgress& p, const CellResult*) { max_running = std::max(max_running, p.running); };
  const auto first = run_local(e, o);
  ASSERT_EQ(first.size(), 8u);
  EXPECT_EQ(computed, 8);
  EXPECT_EQ(max_running, 2);
  for (const auto& r : first) {
    EXPECT_TRUE(r.ok) << r.reason;
    EXPECT_FALSE(r.resumed);
    EXPECT_TRUE(fs::exists(dir.path / "cells" / (r.hash + ".json")));
    EXPECT_GT(r.metrics.at("test_vrmse"), 0.0);
    EXPECT_EQ(r.metrics.at("k_used"), 2.0);
    EXPECT_LT(r.metrics.at("stability_margin"), 0.0);
  }
  // Resumed: nothing computed, the same results.
  computed = 0;
  RunProgress last;
  o.on_progress = [&](const RunProgress& p, const CellResult*) { last = p; };
  const auto again = run_local(e, o);
  EXPECT_EQ(computed, 0);
  EXPECT_EQ(last.resumed, 8);
  for (const auto& r : again) EXPECT_TRUE(r.resumed);
  expect_same_figures(first, again);
  // --force: all recomputed, the same figures, with one worker.
  o.force = true;
  o.workers = 1;
  const auto forced = run_local(e, o);
  EXPECT_EQ(computed, 8);
  expect_same_figures(first, forced);
  // The tables: a header and one line per cell; JSON lines parse back.
  const std::string csv = results_csv(e, forced);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 9);
  EXPECT_EQ(csv.rfind("index,hash,dataset,motion,k,max_iterations,solver,stability,seed,status,test_vrmse", 0), 0u) << csv.substr(0, 200);
  std::istringstream lines(results_jsonl(forced));
  std::string line;
  std::vector<CellResult> parsed;
  while (std::getline(lines, line)) parsed.push_back(parse_json_line(line));
  expect_same_figures(forced, parsed);
  EXPECT_EQ(parsed[3].settings.at("solver"), forced[3].settings.at("solver"));
}

TEST(ExperimentRun, AFailingCellIsRecordedWithItsReasonAndTheRestFinish) {
  TempDir dir;
  fs::create_directories(dir.path / "data");
  {
    std::ofstream good(dir.path / "data" / "good.csv");
    good << "demo,t,x,y\n";
    for (int d = 0; d < 3; ++d)
      for (int i = 0; i <= 40; ++i) {
        const double s = i / 40.0;
        good << d << "," << 0.02 * i << "," << (1 - s) * (1 + 0.1 * d) << "," << (1 - s) * (1 - s) * (1 + 0.05 * d) << "\n";
      }
    std::ofstream bad(dir.path / "data" / "bad.csv");
    bad << "demo,t,x,y\n0,0,1,1\n0,0.1,0.5,abc\n0,0.2,0,0\n";
  }
  const fs::path file = dir.path / "exp.yaml";
  std::ofstream(file) << "datasets:\n  - { kind: csv, path: data }\n"
                         "  - { kind: synthetic, name: synth, shapes: [angle, line], demos: 3, points: 50 }\n"
                         "protocol: split 2/1\ntrain: { k: 2, max_iterations: 60 }\n";
  const Experiment e = load_experiment(file.string());
  ASSERT_EQ(e.cells.size(), 4u);
  RunOptions o;
  o.out_dir = (dir.path / "out").string();
  o.workers = 2;
  ::setenv("PBD_EXPERIMENT_TEST_CRASH_MOTION", "angle", 1);  // that cell's worker aborts (SIGABRT)
  const auto results = run_local(e, o);
  ::unsetenv("PBD_EXPERIMENT_TEST_CRASH_MOTION");
  ASSERT_EQ(results.size(), 4u);
  std::map<std::string, CellResult> by;
  for (const auto& r : results) by[r.motion] = r;
  EXPECT_FALSE(by["bad"].ok);
  EXPECT_NE(by["bad"].reason.find("bad.csv"), std::string::npos) << by["bad"].reason;
  EXPECT_FALSE(by["angle"].ok);
  EXPECT_NE(by["angle"].reason.find("worker crashed: signal 6"), std::string::npos) << by["angle"].reason;
  EXPECT_TRUE(by["good"].ok) << by["good"].reason;
  EXPECT_TRUE(by["line"].ok) << by["line"].reason;
  // The failures are finished cells: not recomputed on resume, but with --retry-failed (the crash hook is gone now).
  const auto resumed = run_local(e, o);
  for (const auto& r : resumed) EXPECT_TRUE(r.resumed);
  o.retry_failed = true;
  int computed = 0;
  o.after_record = [&](int n) { computed = n; };
  const auto retried = run_local(e, o);
  EXPECT_EQ(computed, 2);
  for (const auto& r : retried) {
    if (r.motion == "angle") {
      EXPECT_TRUE(r.ok) << r.reason;
    }
  }
  // The data's bytes are in the result key: another good.csv is another cell.
  const std::string before = cell_result_hash(e, e.cells[1]);
  std::ofstream(dir.path / "data" / "good.csv", std::ios::app) << "";
  EXPECT_EQ(cell_result_hash(e, e.cells[1]), before);
  std::ofstream(dir.path / "data" / "good.csv", std::ios::app) << "2,0.82,0,0\n";
  EXPECT_NE(cell_result_hash(e, e.cells[1]), before);
}

TEST(ExperimentRun, AKilledRunContinuesWhereItStopped) {
  TempDir dir;
  const fs::path file = dir.path / "tiny.yaml";
  std::ofstream(file) << kTiny;
  const std::string out = (dir.path / "out").string();
  // A real `pbd experiment run`, killed (SIGKILL, by itself through the test hook) after 3 results it computed.
  const int st = run_pbd("experiment run " + file.string() + " --out " + out + " --workers 2",
                         "PBD_EXPERIMENT_TEST_KILL_AFTER=3");
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 128 + SIGKILL) << "the shell reports the kill";
  int kept = 0;
  for (const auto& f : fs::directory_iterator(fs::path(out) / "cells")) kept += f.path().extension() == ".json" ? 1 : 0;
  EXPECT_GE(kept, 3);
  EXPECT_LT(kept, 8);
  EXPECT_FALSE(fs::exists(fs::path(out) / "results.csv")) << "the killed run wrote no table";
  // The same command again: the kept cells are resumed, the others computed, the table complete.
  const Experiment e = load_experiment(file.string());
  const std::string log = (dir.path / "log.txt").string();
  const int st2 = std::system((std::string(PBD_CLI) + " experiment run " + file.string() + " --out " + out + " 2>" + log).c_str());
  EXPECT_EQ(WEXITSTATUS(st2), 0);
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(text.find("(" + std::to_string(8 - kept) + " computed now, " + std::to_string(kept) + " resumed)"), std::string::npos) << text;
  const auto resumed = read_results(e, out);
  ASSERT_EQ(resumed.size(), 8u);
  // Equal to an uninterrupted run in one process.
  RunOptions o;
  o.out_dir = (dir.path / "fresh").string();
  o.workers = 1;
  expect_same_figures(resumed, run_local(e, o));
  std::ifstream csv(fs::path(out) / "results.csv");
  const std::string table((std::istreambuf_iterator<char>(csv)), {});
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 9);
}

TEST(ExperimentRun, ACellGivesTheFiguresOfPbdBenchForTheSameSetting) {
  // The same motion and options through run_cell and through seds::run_bench (what `pbd bench` prints).
  TempDir dir;
  fs::create_directories(dir.path / "data");
  pbd::seds::SyntheticOptions so;
  so.shape = pbd::seds::SyntheticShape::CShape;
  so.n_demos = 4;
  so.points = 80;
  so.noise_std = 0.002;
  so.seed = 11;
  pbd::seds::write_csv((dir.path / "data" / "c.csv").string(), pbd::seds::make_synthetic_demos(so), false);
  const fs::path file = dir.path / "e.yaml";
  std::ofstream(file) << "datasets: [{ kind: csv, path: data }]\nprotocol: split 3/1\n"
                         "train: { k: 2, solver: slsqp, stability: constraint, max_iterations: 80, seed: 4 }\n";
  const Experiment e = load_experiment(file.string());
  ASSERT_EQ(e.cells.size(), 1u);
  const CellResult r = run_cell(e, e.cells[0]);
  ASSERT_TRUE(r.ok) << r.reason;
  pbd::seds::BenchOptions b;
  b.dataset = pbd::seds::BenchDataset::Csv;
  b.data_dir = (dir.path / "data").string();
  b.protocol = pbd::seds::parse_protocol("split:3/1");
  b.train = cell_config(e, e.cells[0]);
  b.dataset_defaults = false;
  const pbd::seds::BenchReport rep = pbd::seds::run_bench(b);
  ASSERT_EQ(rep.rows.size(), 1u);
  ASSERT_TRUE(rep.rows[0].ok) << rep.rows[0].status;
  EXPECT_EQ(r.metrics.at("test_vrmse"), rep.rows[0].test.vrmse);
  EXPECT_EQ(r.metrics.at("test_sea"), rep.rows[0].test.swept_area);
  EXPECT_EQ(r.metrics.at("train_vrmse"), rep.rows[0].train.vrmse);
  EXPECT_EQ(r.metrics.at("test_reached"), rep.rows[0].reached / 1.0);
  EXPECT_EQ(r.metrics.at("k_used"), 2.0);
}
