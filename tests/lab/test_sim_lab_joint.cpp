// Joint-space execution end to end, from config/compositions/sim_lab_joint.yaml itself (only the DDS domain, the
// controller ports, the output folder and the number of starts changed), in lockstep on the simulator's clock: the
// scripted teacher's demonstrations recorded from the simulated arm in freedrive, the preprocessor taking their joint
// positions (input: joints), a 6-D SEDS model, and the executor running it with speedj (space: joint) from new start
// poses. Every execution converges: ‖q − q*‖ within twice the executor's tolerance (0.3 mrad) after settling, and
// the TCP within 1 mm of FK(q*). DDS domain 45; ursim port_base 1500.
#include "sim_lab_util.hpp"

#include <pbd/composition_loader.hpp>
#include <pbd/seds/ds.hpp>
#include <pbd/seds/model_io.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace fs = std::filesystem;
using pbd::test::find_component;

TEST(SimLabJoint, AJointSpaceModelLearnedFromTheSimulatedArmConvergesFromNewStarts) {
  const fs::path out = fs::temp_directory_path() / ("pbd_sim_lab_joint_" + std::to_string(::getpid()));
  fs::remove_all(out);
  pbd::Composition c = pbd::load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab_joint.yaml");
  c.dds.domain = 45;
  find_component(c, "ursim")->params["port_base"] = int64_t{1500};
  find_component(c, "bridge")->params["port_base"] = int64_t{1500};
  find_component(c, "recorder")->params["dataset_dir"] = (out / "datasets").string();
  // A missed robot/state or two under heavy load (main's known lockstep issue, see the ursim tests) must not refuse a
  // take here: the teacher asks for training only once all N are in, so one refusal would hang the lab. This test
  // is about joint space; the gap check is the recorder's own tests'.
  find_component(c, "recorder")->params["max_gap_s"] = 0.5;
  find_component(c, "trainer")->params["model_dir"] = (out / "models").string();
  auto& runner = find_component(c, "runner")->params;
  runner["report_dir"] = out.string();
  runner["exit_when_done"] = false;
  // three new starts (the lab's default has four): around the first demonstration's start, 5-9 cm away
  runner["start_offsets"] = std::vector<double>{0.05, -0.04, 0.0, -0.04, 0.05, 0.03, 0.06, 0.05, -0.03};
  const double tolerance = std::get<double>(find_component(c, "executor")->params.at("converged_tolerance"));
  ASSERT_EQ(std::get<std::string>(find_component(c, "executor")->params.at("space")), "joint");
  ASSERT_EQ(std::get<std::string>(find_component(c, "preprocessor")->params.at("input")), "joints");
  ASSERT_TRUE(pbd::test::run_lab_until_report(c, out / "report.csv")) << "no report";

  // the model is a joint-space one: d = 6, in rad, frame joints, provably stable (the file format re-verifies)
  const pbd::seds::ModelFile f = pbd::seds::load_model((out / "models" / "arc.yaml").string());
  EXPECT_EQ(f.model.d, 6);
  EXPECT_EQ(f.model.units, "rad");
  EXPECT_EQ(f.model.frame, "joints");
  EXPECT_LT(pbd::seds::stability_margin(f.model), 0);

  std::ifstream md(out / "report.md");
  std::printf("%s\n", std::string((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>()).c_str());
  const auto rows = pbd::test::read_csv(out / "report.csv");
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 11u);
    EXPECT_EQ(r[4], "1") << "start " << r[0] << ": " << r[10];
    // converged at ‖q − q*‖ ≤ tolerance; measured settle_s later, after the ramp-down (as the Cartesian lab's 1 mm
    // for its 0.5 mm tolerance): within twice the tolerance
    EXPECT_LE(std::stod(r[9]), 2 * tolerance) << "start " << r[0] << ": joint error [rad]";
    EXPECT_LE(std::stod(r[6]), 0.001) << "start " << r[0] << ": TCP error [m]";
    EXPECT_GT(std::stod(r[5]), 0.5) << "start " << r[0] << ": it moved (time to converge [s])";
  }
  EXPECT_GT(fs::file_size(out / "sim_lab.png"), 1000u);
  fs::remove_all(out);
}
