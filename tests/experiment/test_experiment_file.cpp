// The experiment file (issue 12 item 1): parsing, validation errors naming file, line and key, the expansion into
// cells, the cells' keys and hashes, and the cells' configurations and demos. Data made by the test (no /work/shared).
#include "pbd/experiment/experiment.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>

namespace fs = std::filesystem;
using namespace pbd;
using namespace pbd::experiment;

namespace {

const char* kSmall = R"(name: small
datasets:
  - kind: synthetic
    shapes: [sshape, cshape]
    demos: 4
    points: 60
    seed: 7
protocol: split 3/1
preprocess:
  trim_speed: 0.01
train:
  max_iterations: 50
grid:
  solver: [slsqp, lbfgs]
  stability: [constraint, parametrised]
  seed: [1, 2]
exclude:
  - { solver: lbfgs, stability: constraint }
metrics: [test_vrmse, test_sea, seconds]
aggregate: [mean, worst, per_motion]
run: { threads_per_cell: 1, workers: 2 }
)";

/// The error a text raises (fails the test if none).
ExperimentError error_of(const std::string& text, const std::string& file = "exp.yaml", LoadOptions o = {}) {
  try {
    parse_experiment(text, file, o);
  } catch (const ExperimentError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return ExperimentError(file, 0, "", "none");
}

/// A temporary folder removed in every case.
struct TempDir {
  fs::path path;
  TempDir() {
    std::mt19937_64 g(std::random_device{}());
    path = fs::temp_directory_path() / ("pbd_experiment_test_" + std::to_string(g()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

}  // namespace

TEST(ExperimentFile, ASmallGridExpandsIntoItsCells) {
  const Experiment e = parse_experiment(kSmall, "dir/small.yaml");
  EXPECT_EQ(e.name, "small");
  ASSERT_EQ(e.datasets.size(), 1u);
  EXPECT_EQ(e.datasets[0].kind, DatasetKind::Synthetic);
  EXPECT_EQ(e.datasets[0].motions, (std::vector<std::string>{"cshape", "sshape"}));
  EXPECT_EQ(e.protocol.kind, ProtocolKind::Split);
  EXPECT_EQ(e.protocol.train, 3);
  EXPECT_EQ(e.protocol.test, 1);
  EXPECT_EQ(e.swept, (std::vector<std::string>{"solver", "stability", "seed"}));
  // 2 × 2 × 2 = 8 combinations, minus lbfgs × constraint (2 seeds) = 6; × 2 motions = 12 cells.
  ASSERT_EQ(e.settings.size(), 6u);
  ASSERT_EQ(e.cells.size(), 12u);
  for (const auto& s : e.settings) EXPECT_FALSE(s.values.at("solver") == "lbfgs" && s.values.at("stability") == "constraint");
  EXPECT_EQ(e.settings[0].label, "seed=1 solver=slsqp stability=constraint");
  EXPECT_EQ(e.metrics, (std::vector<std::string>{"test_vrmse", "test_sea", "seconds"}));
  EXPECT_EQ(e.aggregates, (std::vector<Aggregate>{Aggregate::Mean, Aggregate::Worst, Aggregate::PerMotion}));
  EXPECT_EQ(e.threads_per_cell, 1);
  EXPECT_EQ(e.workers, 2);
  std::set<std::string> hashes;
  for (const auto& c : e.cells) {
    EXPECT_EQ(c.hash.size(), 16u);
    hashes.insert(c.hash);
  }
  EXPECT_EQ(hashes.size(), e.cells.size()) << "every cell has its own hash";
  EXPECT_NE(describe(e).find("12 cells"), std::string::npos) << describe(e);
}

TEST(ExperimentFile, ACellsHashDependsOnWhatDeterminesItAndNothingElse) {
  const Experiment a = parse_experiment(kSmall, "a.yaml");
  // Another name, comments, another order of the grid's keys' values, another workers count: same cells.
  std::string other = kSmall;
  other.replace(other.find("name: small"), 11, "name: renamed  # a comment");
  other.replace(other.find("workers: 2"), 10, "workers: 7");
  const Experiment b = parse_experiment(other, "elsewhere/b.yaml");
  std::set<std::string> ha, hb;
  for (const auto& c : a.cells) ha.insert(c.hash);
  for (const auto& c : b.cells) hb.insert(c.hash);
  EXPECT_EQ(ha, hb);
  // Each thing that determines a cell changes every hash: the data seed, a fixed option, the protocol, threads.
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"seed: 7", "seed: 8"}, {"max_iterations: 50", "max_iterations: 51"}, {"split 3/1", "split 2/1"},
           {"threads_per_cell: 1", "threads_per_cell: 2"}, {"trim_speed: 0.01", "trim_speed: 0.02"}}) {
    std::string t = kSmall;
    t.replace(t.find(from), from.size(), to);
    const Experiment c = parse_experiment(t, "a.yaml");
    ASSERT_EQ(c.cells.size(), a.cells.size());
    for (size_t i = 0; i < c.cells.size(); ++i) EXPECT_EQ(ha.count(c.cells[i].hash), 0u) << from << " -> " << to;
  }
  EXPECT_EQ(fnv1a_hex(""), "cbf29ce484222325");  // the FNV-1a 64 offset basis
  EXPECT_EQ(fnv1a_hex("a"), "af63dc4c8601ec8c");  // published FNV-1a 64 test vector
}

TEST(ExperimentFile, ACellsConfigurationIsTheDefaultsThenTheFileThenItsSetting) {
  const Experiment e = parse_experiment(kSmall, "small.yaml");
  const Cell& c = e.cells[e.cells.size() - 1];
  const Setting& s = e.settings[c.setting];
  const seds::TrainConfig cfg = cell_config(e, c);
  EXPECT_EQ(cfg.seds.max_iterations, 50);
  EXPECT_DOUBLE_EQ(cfg.preprocess.trim_speed, 0.01);
  EXPECT_EQ(cfg.threads, 1);
  EXPECT_EQ(cfg.seed, static_cast<unsigned>(std::stoul(s.values.at("seed"))));
  EXPECT_EQ(std::string(seds::to_string(cfg.seds.stability)), s.values.at("stability"));
  EXPECT_EQ(cfg.k, seds::TrainConfig{}.k) << "not given: the core's default";
  // The demos of a synthetic motion are the generator's, seeded by the file.
  const seds::DemoSet d1 = load_motion(e.datasets[0], "cshape");
  const seds::DemoSet d2 = load_motion(e.datasets[0], "cshape");
  ASSERT_EQ(d1.demos.size(), 4u);
  EXPECT_EQ(d1.demos[0].pos.cols(), 60);
  EXPECT_TRUE(d1.demos[2].pos.isApprox(d2.demos[2].pos, 0.0));
}

TEST(ExperimentFile, CsvFoldersResolveAgainstTheFileAndNameTheirMotions) {
  TempDir dir;
  fs::create_directories(dir.path / "data");
  const std::string csv = "t,x,y\n0,1,1\n0.1,0.5,0.6\n0.2,0.1,0.1\n0.3,0,0\n";
  write(dir.path / "data" / "alpha.csv", csv);
  write(dir.path / "data" / "beta.csv", csv);
  const fs::path file = dir.path / "exp.yaml";
  write(file, "datasets:\n  - { kind: csv, path: data }\nprotocol: all\ntrain: { k: 2 }\n");
  const Experiment e = load_experiment(file.string());
  ASSERT_EQ(e.datasets.size(), 1u);
  EXPECT_EQ(fs::path(e.datasets[0].path), (dir.path / "data").lexically_normal());
  EXPECT_EQ(e.datasets[0].name, "data");
  EXPECT_EQ(e.datasets[0].motions, (std::vector<std::string>{"alpha", "beta"}));
  ASSERT_EQ(e.cells.size(), 2u);
  EXPECT_EQ(e.settings[0].label, "default");
  EXPECT_EQ(load_motion(e.datasets[0], "beta").demos.size(), 1u);
  // A motion that is not there is named with the folder's motions, on its line.
  write(file, "datasets:\n  - kind: csv\n    path: data\n    motions: [alpha, gamma]\nprotocol: all\n");
  try {
    load_experiment(file.string());
    FAIL() << "no error";
  } catch (const ExperimentError& err) {
    EXPECT_EQ(err.line, 4);
    EXPECT_EQ(err.key, "datasets[0].motions[1]");
    EXPECT_NE(std::string(err.what()).find("no motion 'gamma'"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find("alpha, beta"), std::string::npos) << err.what();
  }
  // A missing folder is named on the path's line.
  write(file, "datasets:\n  - kind: helloworld\n    path: nowhere\nprotocol: all\n");
  try {
    load_experiment(file.string());
    FAIL() << "no error";
  } catch (const ExperimentError& err) {
    EXPECT_EQ(err.line, 3);
    EXPECT_EQ(err.key, "datasets[0].path");
    EXPECT_NE(std::string(err.what()).find("nowhere"), std::string::npos) << err.what();
  }
  // check_data off: only the syntax (a folder elsewhere, e.g. on a cluster).
  LoadOptions syntax;
  syntax.check_data = false;
  EXPECT_EQ(parse_experiment("datasets:\n  - { kind: lasa, path: /nowhere, motions: [Angle] }\nprotocol: loo\n", "x.yaml", syntax)
                .cells.size(),
            1u);
  EXPECT_THROW(load_experiment((dir.path / "absent.yaml").string()), ExperimentError);
}

TEST(ExperimentFile, AListGivesItsCombinationsInOrder) {
  const Experiment e = parse_experiment(R"(datasets: [{ kind: synthetic, shapes: [line], demos: 3 }]
protocol: leave-one-demo-out
list:
  - { solver: slsqp, stability: constraint, k: 2 }
  - { solver: lbfgs, stability: parametrised }
  - { velocity: savitzky_golay, sg_window: 7 }
)",
                                        "l.yaml");
  EXPECT_EQ(e.protocol.kind, ProtocolKind::LeaveOneDemoOut);
  ASSERT_EQ(e.settings.size(), 3u);
  EXPECT_EQ(e.settings[0].line, 4);
  EXPECT_EQ(e.settings[2].line, 6);
  EXPECT_EQ(e.swept, (std::vector<std::string>{"solver", "stability", "k", "velocity", "sg_window"}));
  EXPECT_EQ(cell_config(e, e.cells[2]).preprocess.sg_window, 7);
  EXPECT_EQ(cell_config(e, e.cells[0]).k, 2);
}

struct BadCase {
  const char* what;
  std::string text;
  int line;
  std::string key;
  std::string message;  ///< a part of the message
};

TEST(ExperimentFile, EveryErrorNamesFileLineAndKey) {
  const std::string ds = "datasets: [{ kind: synthetic, shapes: [sshape], demos: 4 }]\n";
  const std::vector<BadCase> cases = {
      {"not yaml", "datasets: [\n", 2, "", "not valid YAML"},
      {"not a map", "- a\n- b\n", 1, "", "is a map"},
      {"unknown top key", ds + "protocol: all\ngird: {}\n", 3, "gird", "unknown key `gird`"},
      {"duplicate key", ds + "protocol: all\nprotocol: all\n", 3, "protocol", "duplicate key"},
      {"no datasets", "protocol: all\n", 1, "datasets", "missing"},
      {"datasets empty", "datasets: []\nprotocol: all\n", 1, "datasets", "empty"},
      {"no kind", "datasets:\n  - { shapes: [sshape] }\nprotocol: all\n", 2, "datasets[0].kind", "missing"},
      {"bad kind", "datasets:\n  - { kind: lasso, path: x }\nprotocol: all\n", 2, "datasets[0].kind", "unknown dataset kind 'lasso'"},
      {"bad shape", "datasets:\n  - kind: synthetic\n    shapes: [sshape, zshape]\nprotocol: all\n", 3, "datasets[0].shapes", "zshape"},
      {"synthetic option on csv", "datasets:\n  - kind: csv\n    path: x\n    demos: 3\nprotocol: all\n", 4, "datasets[0].demos", "only for kind: synthetic"},
      {"demos out of range", "datasets:\n  - kind: synthetic\n    shapes: [line]\n    demos: 0\nprotocol: all\n", 4, "datasets[0].demos", "out of range"},
      {"no path", "datasets:\n  - { kind: csv }\nprotocol: all\n", 2, "datasets[0].path", "missing"},
      {"same name twice", "datasets:\n  - { kind: synthetic, shapes: [line] }\n  - { kind: synthetic, shapes: [angle] }\nprotocol: all\n", 3, "datasets[1].name", "already used (line 2)"},
      {"no protocol", ds, 1, "protocol", "missing"},
      {"bad protocol", ds + "protocol: half\n", 2, "protocol", "unknown protocol 'half'"},
      {"bad split", ds + "protocol: split 3\n", 2, "protocol", "split N/M"},
      {"split needs more demos", ds + "protocol: split 3/2\n", 1, "datasets[0].demos", "needs 5"},
      {"unknown train key", ds + "protocol: all\ntrain:\n  k: 3\n  solvr: slsqp\n", 5, "train.solvr", "unknown key `solvr`"},
      {"preprocess key in train", ds + "protocol: all\ntrain:\n  sg_window: 5\n", 4, "train.sg_window", "unknown key"},
      {"bad fixed value", ds + "protocol: all\ntrain:\n  k: 90\n", 4, "train.k", "out of range [1, 50]"},
      {"bad grid value", ds + "protocol: all\ngrid:\n  solver:\n    - slsqp\n    - slsq\n", 6, "grid.solver[1]", "unknown solver 'slsq'"},
      {"grid value not a list", ds + "protocol: all\ngrid:\n  k: 3\n", 4, "grid.k", "expected a list"},
      {"grid value twice", ds + "protocol: all\ngrid:\n  k: [2, 3, 2]\n", 4, "grid.k[2]", "given twice"},
      {"grid and fixed", ds + "protocol: all\ntrain: { k: 2 }\ngrid:\n  k: [2, 3]\n", 5, "grid.k[0]", "also fixed in `train:` (line 3)"},
      {"bad combination", ds + "protocol: all\ngrid:\n  solver: [lbfgs]\n  stability: [constraint]\n", 4, "grid", "lbfgs handles no constraints"},
      {"even window", ds + "protocol: all\npreprocess:\n  velocity: savitzky_golay\n  sg_window: 8\n", 5, "preprocess.sg_window", "odd"},
      {"grid and list", ds + "protocol: all\ngrid: { k: [2] }\nlist:\n  - { k: 3 }\n", 5, "list", "not both"},
      {"list entry unknown", ds + "protocol: all\nlist:\n  - { k: 3 }\n  - { kay: 3 }\n", 5, "list[1].kay", "unknown key `kay`"},
      {"list duplicate", ds + "protocol: all\nlist:\n  - { k: 3 }\n  - { k: 3 }\n", 5, "list[1]", "same settings as list[0]"},
      {"exclude unknown key", ds + "protocol: all\ngrid: { k: [2, 3] }\nexclude:\n  - { seed: 1 }\n", 5, "exclude[0].seed", "unknown key"},
      {"exclude matches nothing", ds + "protocol: all\ngrid: { k: [2, 3] }\nexclude:\n  - { k: 4 }\n", 5, "exclude[0]", "matches no combination"},
      {"exclude everything", ds + "protocol: all\ngrid: { k: [2] }\nexclude:\n  - { k: 2 }\n", 5, "exclude", "every combination"},
      {"bad metric", ds + "protocol: all\nmetrics: [test_vrmse, accuracy]\n", 3, "metrics", "unknown metric 'accuracy'"},
      {"bad aggregate", ds + "protocol: all\naggregate: [mean, max]\n", 3, "aggregate", "unknown aggregation 'max'"},
      {"bad threads", ds + "protocol: all\nrun:\n  threads_per_cell: 0\n", 4, "run.threads_per_cell", "out of range"},
      {"bad bool", ds + "protocol: all\npreprocess: { shift_to_target: maybe }\n", 3, "preprocess.shift_to_target", "not a boolean"},
      {"loo one demo", "datasets: [{ kind: synthetic, shapes: [line], demos: 1 }]\nprotocol: loo\n", 1, "datasets[0].demos", "at least 2"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const ExperimentError e = error_of(c.text, "config/experiments/bad.yaml");
    EXPECT_EQ(e.file, "config/experiments/bad.yaml");
    EXPECT_EQ(e.line, c.line) << e.what();
    EXPECT_EQ(e.key, c.key) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
    const std::string prefix = "config/experiments/bad.yaml:" + std::to_string(c.line) + ": ";
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u) << e.what();
  }
}

TEST(ExperimentFile, DamagedCopiesAreParsedOrRefusedNeverACrash) {
  // Seeded damage to the small file: every copy parses or throws ExperimentError (never anything else).
  std::mt19937_64 g(12);
  const std::string base = kSmall;
  const std::string alphabet = "{}[],:-#\n 0123456789abcxyz'\"&*!|>";
  int refused = 0, parsed = 0;
  for (int i = 0; i < 400; ++i) {
    std::string t = base;
    const int edits = 1 + static_cast<int>(g() % 4);
    for (int k = 0; k < edits; ++k) {
      const size_t pos = g() % t.size();
      switch (g() % 3) {
        case 0: t[pos] = alphabet[g() % alphabet.size()]; break;
        case 1: t.erase(pos, 1 + g() % 8); break;
        default: t.insert(pos, 1, alphabet[g() % alphabet.size()]); break;
      }
      if (t.empty()) t = "x";
    }
    try {
      parse_experiment(t, "damaged.yaml");
      ++parsed;
    } catch (const ExperimentError&) {
      ++refused;
    }
  }
  EXPECT_EQ(parsed + refused, 400);
  EXPECT_GT(refused, 100);
}

TEST(ExperimentFile, TheShippedExperimentsAreValid) {
  int n = 0;
  for (const auto& f : fs::directory_iterator(fs::path(PBD_SOURCE_DIR) / "config" / "experiments")) {
    if (f.path().extension() != ".yaml") continue;
    SCOPED_TRACE(f.path().string());
    LoadOptions syntax;
    syntax.check_data = false;  // the shipped CSV folders are not used by tests (their motions are not listed then)
    const Experiment e = load_experiment(f.path().string(), syntax);
    EXPECT_FALSE(e.settings.empty());
    ++n;
  }
  EXPECT_GE(n, 1);
}

TEST(ExperimentFile, ADatasetMayHaveItsOwnProtocolAndPathsTakeVariables) {
  TempDir dir;
  fs::create_directories(dir.path / "d");
  write(dir.path / "d" / "m.csv", "t,x\n0,1\n0.1,0.5\n0.2,0\n");
  ::setenv("PBD_EXPERIMENT_TEST_DIR", dir.path.c_str(), 1);
  const Experiment e = parse_experiment(
      "datasets:\n"
      "  - { kind: csv, path: '${PBD_EXPERIMENT_TEST_DIR}/d', protocol: all }\n"
      "  - { kind: csv, name: two, path: '${PBD_EXPERIMENT_NOT_SET_ANYWHERE:-" + dir.path.string() + "}/d' }\n"
      "  - { kind: synthetic, shapes: [line], demos: 5 }\n"
      "protocol: split 3/2\n",
      "v.yaml");
  ::unsetenv("PBD_EXPERIMENT_TEST_DIR");
  ASSERT_EQ(e.datasets.size(), 3u);
  EXPECT_EQ(fs::path(e.datasets[0].path), (dir.path / "d").lexically_normal());
  EXPECT_EQ(e.datasets[1].path, e.datasets[0].path);
  EXPECT_EQ(e.datasets[0].protocol.kind, ProtocolKind::All);
  EXPECT_EQ(e.datasets[2].protocol.kind, ProtocolKind::Split);
  EXPECT_NE(e.cells[0].hash, e.cells[1].hash) << "the protocol is in the key";
  const ExperimentError err = error_of("datasets:\n  - { kind: csv, path: '${PBD_EXPERIMENT_NOT_SET_ANYWHERE}/d' }\nprotocol: all\n");
  EXPECT_EQ(err.line, 2);
  EXPECT_EQ(err.key, "datasets[0].path");
  EXPECT_NE(std::string(err.what()).find("is not set"), std::string::npos) << err.what();
  const ExperimentError bad = error_of("datasets:\n  - { kind: synthetic, shapes: [line], protocol: split 9 }\nprotocol: all\n");
  EXPECT_EQ(bad.key, "datasets[0].protocol");
}
