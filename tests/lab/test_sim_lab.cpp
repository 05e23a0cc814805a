// The whole teach → learn → run loop headless, from config/compositions/sim_lab.yaml itself (only the DDS domain, the
// controller ports and the output folder changed): each of its processes is a ProcessHost of its own (its own
// participant, as under `pbd launch`), every process but the simulator's on the simulator's clock in lockstep, so
// the machine's load changes the wall time, not the motion. The scripted teacher gives N demonstrations through the
// simulated hand in freedrive, the recorder writes and publishes them, the preprocessor and trainer make a verified
// model on models/ds, and the lab runner executes it from every new start pose: each converges within 1 mm.
// Then the same lab with the demonstrations replayed from the recorded files (replay_lab.yaml: demo_player replaces
// teacher + recorder). DDS domains 230 and 60; ursim port_base 1200 and 1230.
#include "sim_lab_util.hpp"

#include <pbd/composition_loader.hpp>
#include <pbd/runtime.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace std::chrono_literals;

using pbd::test::find_component;
using pbd::test::read_csv;

namespace {
pbd::ComponentInstance* find(pbd::Composition& c, const std::string& name) { return find_component(c, name); }
}  // namespace

TEST(SimLab, TaughtLearnedAndExecutedFromEveryNewStartWithin1mm) {
  const fs::path out = fs::temp_directory_path() / ("pbd_sim_lab_" + std::to_string(::getpid()));
  fs::remove_all(out);
  pbd::Composition c = pbd::load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab.yaml");
  c.dds.domain = 230;
  find(c, "ursim")->params["port_base"] = int64_t{1200};
  find(c, "bridge")->params["port_base"] = int64_t{1200};
  find(c, "recorder")->params["dataset_dir"] = (out / "datasets").string();
  find(c, "trainer")->params["model_dir"] = (out / "models").string();
  find(c, "runner")->params["report_dir"] = out.string();
  find(c, "runner")->params["exit_when_done"] = false;
  ASSERT_GE(c.processes.size(), 3u);
  ASSERT_TRUE(pbd::test::run_lab_until_report(c, out / "report.csv")) << "no report";

  // demonstrations recorded from the simulated arm, each written at once
  const int64_t n = std::get<int64_t>(find(c, "teacher")->params.at("demos"));
  int files = 0;
  for (const auto& e : fs::directory_iterator(out / "datasets" / "arc"))
    if (e.path().extension() == ".csv") ++files;
  EXPECT_EQ(files, n);
  EXPECT_TRUE(fs::exists(out / "datasets" / "arc" / "joints" / "demo_0000.csv"));
  // a verified model published and written
  EXPECT_TRUE(fs::exists(out / "models" / "arc.yaml"));
  // every execution converged within 1 mm
  const auto rows = read_csv(out / "report.csv");
  const size_t starts = std::get<std::vector<double>>(find(c, "runner")->params.at("start_offsets")).size() / 3;
  ASSERT_EQ(rows.size(), starts);
  std::ifstream md(out / "report.md");
  std::printf("%s\n", std::string((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>()).c_str());
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 11u);
    EXPECT_EQ(r[4], "1") << "start " << r[0] << ": " << r[10];
    EXPECT_LE(std::stod(r[6]), 0.001) << "start " << r[0];
  }
  EXPECT_GT(fs::file_size(out / "sim_lab.png"), 1000u);

  // Per-component replacement: config/compositions/replay_lab.yaml, the recorded dataset played by demo_player
  // instead of taught (domain 60, ports + 1230): the rest of the lab is unchanged and every execution converges.
  pbd::Composition r = pbd::load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/replay_lab.yaml");
  r.dds.domain = 60;
  find(r, "ursim")->params["port_base"] = int64_t{1230};
  find(r, "bridge")->params["port_base"] = int64_t{1230};
  find(r, "player")->params["path"] = (out / "datasets" / "arc").string();
  find(r, "trainer")->params["model_dir"] = (out / "replay" / "models").string();
  find(r, "runner")->params["report_dir"] = (out / "replay").string();
  find(r, "runner")->params["exit_when_done"] = false;
  ASSERT_TRUE(pbd::test::run_lab_until_report(r, out / "replay" / "report.csv")) << "no replay report";
  const auto replayed = read_csv(out / "replay" / "report.csv");
  ASSERT_EQ(replayed.size(), starts);
  for (const auto& row : replayed) {
    ASSERT_EQ(row.size(), 11u);
    EXPECT_EQ(row[4], "1") << "replay start " << row[0] << ": " << row[10];
    EXPECT_LE(std::stod(row[6]), 0.001) << "replay start " << row[0];
  }
  fs::remove_all(out);
}

// A take the recorder refuses does not hang the lab: the teacher, told by demos/processed that fewer than N
// demonstrations were accepted, teaches further takes (up to max_takes) and then trains. Here the recorder refuses
// every take shorter than 2.6 s (the seeded takes last 2.4-3.4 s: the 3rd is refused, so a 4th is taught). Domain 49, ursim ports + 1560.
TEST(SimLab, RefusedTakesAreTaughtAgainAndTheLabStillEnds) {
  const fs::path out = fs::temp_directory_path() / ("pbd_sim_lab_refused_" + std::to_string(::getpid()));
  fs::remove_all(out);
  pbd::Composition c = pbd::load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab.yaml");
  c.dds.domain = 49;
  find(c, "ursim")->params["port_base"] = int64_t{1560};
  find(c, "bridge")->params["port_base"] = int64_t{1560};
  find(c, "teacher")->params["demos"] = int64_t{3};
  find(c, "teacher")->params["speed_variation"] = 0.5;
  find(c, "teacher")->params["max_takes"] = int64_t{10};
  find(c, "recorder")->params["min_duration_s"] = 2.9;
  find(c, "recorder")->params["dataset_dir"] = (out / "datasets").string();
  find(c, "trainer")->params["model_dir"] = (out / "models").string();
  find(c, "runner")->params["report_dir"] = out.string();
  find(c, "runner")->params["exit_when_done"] = false;
  find(c, "runner")->params["start_offsets"] = std::vector<double>{0.03, -0.02, 0.02};
  ASSERT_TRUE(pbd::test::run_lab_until_report(c, out / "report.csv", std::chrono::seconds(240))) << "no report";
  int files = 0;
  for (const auto& e : fs::directory_iterator(out / "datasets" / "arc"))
    if (e.path().extension() == ".csv") ++files;
  EXPECT_EQ(files, 3);   // the three accepted takes of those taught
  const auto rows = read_csv(out / "report.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0][4], "1") << rows[0][10];
  fs::remove_all(out);
}
