// `pbd calibrate camera --from DIR --write FILE` end to end (the built pbd): a recorded folder of synthetic
// frames + poses at a known extrinsic → the extrinsic and residual written into the composition's safety
// monitor parameters; bad folders and degenerate pose sets exit 1 naming the file / the reason.
#include "vision_fixture.hpp"

#include <pbd/vision/calibration_folder.hpp>

#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>

using namespace pbd;
using namespace pbd::vision;
using namespace pbd::vision::test;
namespace fs = std::filesystem;

namespace {

struct CliRun {
  int code = -1;
  std::string out;
};

CliRun pbd_cli(const std::string& args) {
  CliRun r;
  FILE* p = popen((std::string(PBD_CLI) + " " + args + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) r.out += buf.data();
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string temp_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

void write_folder(const std::string& dir, int poses) {
  CalibrationConfig cfg;
  scene::Scene s = calibration_scene(cfg, calibration_camera(), 1.4e-3);
  scene::Renderer r(s.sensor);
  std::vector<CalibrationSample> samples;
  const auto qs = calibration_poses(poses, 3);
  for (std::size_t i = 0; i < qs.size(); ++i) samples.push_back({render_pose(r, s, cfg, qs[i], 3, i), qs[i], ""});
  write_calibration_folder(dir, samples);
}

const char* kLab = R"(# the lab with its safety monitor
name: lab
processes:
  - name: safety
    components:
      - type: safety_monitor
        name: monitor
        params: { robot_id: ur10 }   # extrinsic and residual from pbd calibrate camera
  - name: capture
    components:
      - type: vision_demo_capture
        name: capture
        params:
          dataset: drawn
)";

}  // namespace

TEST(CalibrateCli, FromAFolderIntoTheCompositionsParameters) {
  const std::string dir = temp_dir("calib_folder");
  write_folder(dir + "/frames", 12);
  const std::string yaml = dir + "/lab.yaml";
  std::ofstream(yaml) << kLab;
  const CliRun r = pbd_cli("calibrate camera --from " + dir + "/frames --write " + yaml + " --component monitor --component capture");
  std::printf("%s", r.out.c_str());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("residual: rms"), std::string::npos);
  EXPECT_NE(r.out.find("written to " + yaml), std::string::npos);
  const YAML::Node params = YAML::LoadFile(yaml)["processes"][0]["components"][0]["params"];
  ASSERT_TRUE(params["camera_pose"]) << r.out;
  ur::Vec6 pose{};
  for (int i = 0; i < 6; ++i) pose[static_cast<std::size_t>(i)] = params["camera_pose"][i].as<double>();
  const ur::Transform got = ur::pose_to_transform(pose), truth = calibration_camera();
  EXPECT_LT(distance(got.p, truth.p), 0.005);
  EXPECT_LT(rotation_error(got, truth), 0.005);
  const double residual = params["calibration_residual"].as<double>();
  EXPECT_GT(residual, 0.0);
  EXPECT_LT(residual, 0.006);
  EXPECT_EQ(params["robot_id"].as<std::string>(), "ur10");
  std::ifstream in(yaml);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("# extrinsic and residual from pbd calibrate camera"), std::string::npos) << text;
  // the second component got the same values, in its block params
  const YAML::Node capture = YAML::LoadFile(yaml)["processes"][1]["components"][0]["params"];
  ASSERT_TRUE(capture["camera_pose"]) << text;
  EXPECT_EQ(capture["camera_pose"][2].as<double>(), params["camera_pose"][2].as<double>());
  EXPECT_EQ(capture["calibration_residual"].as<double>(), residual);
  EXPECT_EQ(capture["dataset"].as<std::string>(), "drawn");
  // what is written is what the component declares: a composition of the capture alone validates after it
  const std::string alone = dir + "/capture.yaml";
  std::ofstream(alone) << "name: capture\nprocesses:\n  - name: capture\n    components:\n      - type: vision_demo_capture\n"
                          "        name: capture\n        params: { camera_pose: [0, 0, 0, 0, 0, 0] }\n";
  ASSERT_EQ(pbd_cli("calibrate camera --from " + dir + "/frames --write " + alone + " --component capture").code, 0);
  const CliRun v = pbd_cli("validate " + alone);
  EXPECT_EQ(v.code, 0) << v.out;
}

TEST(CalibrateCli, BadFoldersAndTooFewPosesExitOne) {
  const std::string dir = temp_dir("calib_bad");
  write_folder(dir + "/two", 2);
  CliRun r = pbd_cli("calibrate camera --from " + dir + "/two");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("too few poses with the marker seen"), std::string::npos) << r.out;
  write_folder(dir + "/bad", 2);
  std::ofstream(dir + "/bad/poses.csv") << "# q\n0,1,2,3,4,5\n0,1,2,x,4,5\n";
  r = pbd_cli("calibrate camera --from " + dir + "/bad");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("poses.csv:3: value 4 `x` is not a number"), std::string::npos) << r.out;
  std::ofstream(dir + "/bad/poses.csv") << "0,1,2,3,4,5\n";
  r = pbd_cli("calibrate camera --from " + dir + "/bad");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("1 poses for 2 depth frames"), std::string::npos) << r.out;
  r = pbd_cli("calibrate camera --from " + dir + "/nothing");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("nothing/poses.csv: cannot read"), std::string::npos) << r.out;
  r = pbd_cli("calibrate camera");
  EXPECT_EQ(r.code, 2) << r.out;
  r = pbd_cli("calibrate camera --from " + dir + "/two --marker-radius 0.9");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("radius = 0.9"), std::string::npos) << r.out;
}
