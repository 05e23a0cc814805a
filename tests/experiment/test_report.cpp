// Reports, comparisons, shards and merge (issue 12 items 3-4): aggregations, the Markdown report's best settings,
// rankings, per-motion and failed tables on known results; compare flags differences by direction and tolerance;
// three concurrent shard processes (one chosen by SLURM_ARRAY_TASK_ID/COUNT) merged equal the unsharded run.
#include "pbd/experiment/plots.hpp"
#include "pbd/experiment/report.hpp"
#include "pbd/seds/plot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <sys/wait.h>

namespace fs = std::filesystem;
using namespace pbd::experiment;

namespace {

const char* kGrid = R"(name: grid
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
  seed: [1, 2, 3]
metrics: [test_vrmse, test_reached]
aggregate: [mean, worst, per_motion]
)";

struct TempDir {
  fs::path path;
  TempDir() {
    std::mt19937_64 g(std::random_device{}());
    path = fs::temp_directory_path() / ("pbd_experiment_report_" + std::to_string(g()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

/// Made-up results for the cells of `e`: test_vrmse = setting index + 1 + motion offset, test_reached 1.
std::vector<CellResult> made_up(const Experiment& e) {
  std::vector<CellResult> out;
  for (const Cell& c : e.cells) {
    CellResult r;
    r.hash = c.hash;
    r.index = c.index;
    r.dataset = e.datasets[c.dataset].name;
    r.motion = c.motion;
    r.setting = e.settings[c.setting].label;
    r.ok = true;
    r.status = "ok";
    r.metrics["test_vrmse"] = (c.setting == 4 ? 0.5 : c.setting + 1.0) + (c.motion == "line" ? 10.0 : 0.0);
    r.metrics["test_reached"] = 1.0;
    r.metrics["seconds"] = 0.1 * c.index;
    out.push_back(r);
  }
  return out;
}

}  // namespace

TEST(ExperimentReport, Aggregations) {
  const double nan = std::nan("");
  EXPECT_DOUBLE_EQ(aggregate({1, 2, 6, nan}, Aggregate::Mean, true), 3.0);
  EXPECT_DOUBLE_EQ(aggregate({4, 1, 2, 3}, Aggregate::Median, true), 2.5);
  EXPECT_DOUBLE_EQ(aggregate({4, 1, 2}, Aggregate::Median, true), 2.0);
  EXPECT_DOUBLE_EQ(aggregate({4, 1, 2}, Aggregate::Worst, true), 4.0);
  EXPECT_DOUBLE_EQ(aggregate({0.5, 1, 0.75}, Aggregate::Worst, false), 0.5);
  EXPECT_TRUE(std::isnan(aggregate({nan}, Aggregate::Mean, true)));
}

TEST(ExperimentReport, BestSettingRankingPerMotionAndFailures) {
  const Experiment e = parse_experiment(kGrid, "grid.yaml");
  ASSERT_EQ(e.settings.size(), 6u);
  auto rs = made_up(e);
  // Setting 4 is the best (0.5 and 10.5: mean 5.5); setting 0 gets a failed cell: ranked after every complete one.
  rs[0].ok = false;
  rs[0].status = "failed";
  rs[0].reason = "training failed (failed): no feasible point";
  const std::string md = report_markdown(e, rs);
  const std::string best = "| test_vrmse | lower | " + e.settings[4].label + " | 5.5 | " + e.settings[1].label + " | 7 |";
  EXPECT_NE(md.find(best), std::string::npos) << md;
  const std::string ranking = md.substr(md.find("## Ranking by test_vrmse"));
  const auto pos = [&](int s) { return ranking.find("| " + e.settings[s].label + " |"); };
  EXPECT_LT(pos(4), pos(1));
  EXPECT_LT(pos(1), pos(2));
  EXPECT_LT(pos(5), pos(0)) << "a setting with a failed cell ranks last";
  EXPECT_NE(ranking.find("| 1 | " + e.settings[4].label + " | 5.5 | 10.5 | 0 |"), std::string::npos) << ranking;
  EXPECT_NE(md.find("## test_vrmse per motion"), std::string::npos);
  EXPECT_NE(md.find("| " + e.settings[0].label + " | failed | 1 |"), std::string::npos) << md;  // motions sorted: line, sshape
  EXPECT_NE(md.find("## Failed cells"), std::string::npos);
  EXPECT_NE(md.find("no feasible point"), std::string::npos);
  EXPECT_NE(md.find("11 ok, 1 failed"), std::string::npos);
}

TEST(ExperimentReport, CompareFlagsDifferencesByDirectionAndTolerance) {
  const Experiment e = parse_experiment(kGrid, "grid.yaml");
  const auto a = made_up(e);
  auto b = a;
  EXPECT_TRUE(compare_results(a, b).same());
  b[1].metrics["test_vrmse"] *= 1.005;  // within 1 %
  b[2].metrics["seconds"] = 99;         // times are not compared by default
  EXPECT_TRUE(compare_results(a, b).same());
  CompareOptions times;
  times.include_times = true;
  EXPECT_FALSE(compare_results(a, b, times).same());
  b[3].metrics["test_vrmse"] *= 0.5;    // better
  b[4].metrics["test_reached"] = 0.5;   // worse (higher is better)
  b[5].ok = false;
  b[5].status = "failed";
  b[5].reason = "worker crashed: signal 11 (Segmentation fault)";
  b.pop_back();                          // only in A
  const Comparison c = compare_results(a, b, {}, "before", "after");
  EXPECT_FALSE(c.same());
  EXPECT_EQ(c.matched, 11);
  EXPECT_EQ(c.only_a, 1);
  EXPECT_EQ(c.only_b, 0);
  EXPECT_EQ(c.status_changed, 1);
  EXPECT_EQ(c.differing, 2);
  EXPECT_EQ(c.better, 1);
  EXPECT_EQ(c.worse, 2);
  EXPECT_NE(c.markdown.find("| test_vrmse | " ), std::string::npos);
  EXPECT_NE(c.markdown.find("-50.0 % | **better**"), std::string::npos) << c.markdown;
  EXPECT_NE(c.markdown.find("| test_reached | 1 → 0.5 | -50.0 % | **worse** |"), std::string::npos) << c.markdown;
  EXPECT_NE(c.markdown.find("Segmentation fault"), std::string::npos);
  EXPECT_NE(c.markdown.find("only in before"), std::string::npos);
  // The JSON lines round trip.
  EXPECT_TRUE(compare_results(a, parse_results_jsonl(results_jsonl(a), "a.jsonl")).same());
  EXPECT_THROW(parse_results_jsonl("{\"hash\": 1}\n", "x.jsonl"), pbd::seds::Error);
}

TEST(ExperimentShards, ThreeShardProcessesMergedEqualTheUnshardedRun) {
  TempDir dir;
  const fs::path file = dir.path / "grid.yaml";
  std::ofstream(file) << kGrid;
  const std::string pbd = PBD_CLI, f = file.string(), d = dir.path.string();
  // Three shard processes at once, the third chosen by the job-array variables (ids 1..3: SLURM_ARRAY_TASK_MIN 1).
  const std::string cmd = "(" + pbd + " experiment run " + f + " --shard 0/3 --workers 1 --out " + d + "/s0 &" + pbd +
                          " experiment run " + f + " --shard 1/3 --workers 1 --out " + d + "/s1 &" +
                          "SLURM_ARRAY_TASK_ID=3 SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_COUNT=3 " + pbd + " experiment run " +
                          f + " --workers 1 --out " + d + "/s2 & wait) >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const Experiment e = load_experiment(f);
  ASSERT_EQ(e.cells.size(), 12u);
  for (int s = 0; s < 3; ++s) {
    const auto part = read_results(e, d + "/s" + std::to_string(s));
    ASSERT_EQ(part.size(), 4u) << "shard " << s;
    for (const auto& r : part) EXPECT_EQ(r.index % 3, s);
  }
  ASSERT_EQ(std::system((pbd + " experiment merge " + f + " " + d + "/s0 " + d + "/s1 " + d + "/s2 -o " + d + "/merged >/dev/null 2>&1").c_str()), 0);
  // A merge with a shard missing says so (exit 1).
  EXPECT_NE(std::system((pbd + " experiment merge " + f + " " + d + "/s0 -o " + d + "/partial >/dev/null 2>&1").c_str()), 0);
  ASSERT_EQ(std::system((pbd + " experiment run " + f + " --workers 2 --out " + d + "/whole >/dev/null 2>&1").c_str()), 0);
  const auto merged = read_results(e, d + "/merged");
  const auto whole = read_results(e, d + "/whole");
  const Comparison c = compare_results(whole, merged, CompareOptions{0.0, 0.0, false});
  EXPECT_TRUE(c.same()) << c.markdown;
  EXPECT_EQ(c.matched, 12);
  EXPECT_EQ(std::system((pbd + " experiment compare " + d + "/whole " + d + "/merged --tolerance 0 >/dev/null 2>&1").c_str()), 0);
  // The report of the merged results.
  ASSERT_EQ(std::system((pbd + " experiment report " + f + " --out " + d + "/merged >/dev/null 2>&1").c_str()), 0);
  std::ifstream md(d + "/merged/report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), {});
  EXPECT_NE(text.find("## Best setting per metric"), std::string::npos);
  EXPECT_NE(text.find("12 of 12 cells with results, 12 ok, 0 failed"), std::string::npos) << text.substr(0, 400);
}

TEST(ExperimentReport, DamagedResultLinesAreReadOrRefusedNeverACrash) {
  // Result files come from disk: seeded damage to real lines parses or throws seds::Error naming the line.
  const Experiment e = parse_experiment(kGrid, "grid.yaml");
  const std::string text = results_jsonl(made_up(e));
  std::mt19937_64 g(21);
  const std::string alphabet = "{}[],:\"\\0123456789.eE-+ nulltrue\n";
  int refused = 0;
  for (int i = 0; i < 500; ++i) {
    std::string t = text;
    for (int k = 0, n = 1 + static_cast<int>(g() % 6); k < n; ++k) {
      const size_t pos = g() % t.size();
      if (g() % 2) t[pos] = alphabet[g() % alphabet.size()];
      else t.erase(pos, 1 + g() % 12);
      if (t.empty()) t = "{";
    }
    try {
      parse_results_jsonl(t, "damaged.jsonl");
    } catch (const pbd::seds::Error& err) {
      ++refused;
      EXPECT_EQ(std::string(err.what()).rfind("damaged.jsonl:", 0), 0u) << err.what();
    }
  }
  EXPECT_GT(refused, 100);
}

TEST(ExperimentPlots, ABarPerSettingAsTallAsItsSummary) {
  TempDir dir;
  const Experiment e = parse_experiment(kGrid, "grid.yaml");
  const auto rs = made_up(e);
  const std::string png = (dir.path / "bars.png").string();
  const BarLayout L = plot_setting_bars(e, rs, "test_vrmse", png);
  const pbd::seds::RgbaImage img = pbd::seds::read_png(png);
  EXPECT_EQ(img.width, L.width);
  EXPECT_EQ(img.height, L.height);
  ASSERT_EQ(L.bars.size(), 6u);
  for (const auto& b : L.bars) {
    SCOPED_TRACE("setting " + std::to_string(b.setting));
    // Mean over motions: (s + 1 + s + 11) / 2 = s + 6, setting 4: 5.5; the tallest (setting 5: 11) reaches the top.
    EXPECT_DOUBLE_EQ(b.value, b.setting == 4 ? 5.5 : b.setting + 6.0);
    const auto inside = img.at(static_cast<int>(b.x), static_cast<int>((b.top + L.baseline) / 2));
    EXPECT_LT(inside[0], 100);
    EXPECT_GT(inside[2], 150) << "blue inside the bar";
    const auto above = img.at(static_cast<int>(b.x), static_cast<int>(b.top) - 6);
    EXPECT_GT(above[0], 200);
  }
  EXPECT_GT(L.bars[4].top, L.bars[1].top) << "5.5 is drawn shorter than 7";
  EXPECT_NEAR(L.bars[5].top, L.baseline - (L.baseline - 40.0) * 11.0 / 16.0, 1e-9)
      << "scaled so that the largest value (setting 5's worst motion, 16) is at the top (row 40)";
  EXPECT_THROW(plot_setting_bars(e, rs, "accuracy", png), pbd::seds::Error);
  EXPECT_THROW(plot_setting_bars(e, rs, "test_vrmse", (dir.path / "no" / "such" / "x.png").string()), pbd::seds::Error);
}
