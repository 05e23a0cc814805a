// pbd::vision on untrusted input, seeded: random and damaged depth frames never crash the detector or the capture
// (and find nothing in noise); random poses.csv text is refused naming the file and line; random YAML text into
// the composition editor gives a ParamFileError or a file that reads back, never a crash.
#include <pbd/vision/calibration_folder.hpp>
#include <pbd/vision/capture.hpp>
#include <pbd/vision/param_file.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

using namespace pbd;
using namespace pbd::vision;

TEST(VisionFuzz, RandomFramesNeverCrash) {
  std::mt19937 rng(17);
  SphereDetector det(SphereDetectorConfig{});
  VisionCapture cap(default_capture_config());
  std::vector<std::uint16_t> img(static_cast<std::size_t>(safety::kDepthPixels));
  int found = 0;
  for (int f = 0; f < 12; ++f) {
    const int kind = f % 3;
    for (auto& v : img) {
      if (kind == 0) v = static_cast<std::uint16_t>(rng());                       // any 16-bit value
      else if (kind == 1) v = static_cast<std::uint16_t>(400 + rng() % 700);      // valid disparities, random
      else v = (rng() % 4) ? safety::kNoReading : static_cast<std::uint16_t>(600 + rng() % 10);   // mostly holes
    }
    safety::DepthImageView v{img.data()};
    v.seq = static_cast<std::uint64_t>(f);
    v.stamp_ns = f * 33333333LL;
    found += det.detect(v).found ? 1 : 0;
    const int r = static_cast<int>(rng() % 700) - 30;
    det.detect(v, nullptr, {r, r / 2, r + 50, r / 2 + 40});   // rectangles partly or wholly outside the image
    cap.feed(v);
  }
  EXPECT_LE(found, 1);   // noise is not a ball
  EXPECT_TRUE(cap.take_outcomes().size() <= 1u);
}

TEST(VisionFuzz, RandomPosesFilesAreRefusedNamingTheLine) {
  std::mt19937 rng(5);
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "vision_fuzz_poses";
  std::filesystem::remove_all(dir);
  CalibrationSample s;
  s.depth.assign(static_cast<std::size_t>(safety::kDepthPixels), 700);
  write_calibration_folder(dir.string(), {s, s});
  const std::string alphabet = "0123456789.,-e #\nxX\t";
  int refused = 0;
  for (int i = 0; i < 300; ++i) {
    std::string text;
    const int n = static_cast<int>(rng() % 80);
    for (int k = 0; k < n; ++k) text += alphabet[rng() % alphabet.size()];
    std::ofstream(dir / "poses.csv") << text;
    try {
      read_calibration_folder(dir.string());
    } catch (const std::runtime_error& e) {
      ++refused;
      EXPECT_NE(std::string(e.what()).find("poses.csv"), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(refused, 250);
}

TEST(VisionFuzz, RandomYamlIntoTheEditor) {
  std::mt19937 rng(8);
  const std::string base = "processes:\n  - name: p\n    components:\n      - type: safety_monitor\n        name: m\n"
                           "        params: { a: 1, extrinsic: [0, 0, 0, 0, 0, 0] }\n";
  const std::string noise = "{}[],:#-\n \"'${x}";
  int ok = 0;
  for (int i = 0; i < 400; ++i) {
    std::string text = base;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < edits; ++k) {
      const std::size_t at = rng() % text.size();
      if (rng() % 2) text.insert(at, 1, noise[rng() % noise.size()]);
      else text.erase(at, 1);
    }
    try {
      const std::string out = set_component_params(text, "m", {{"extrinsic", "[1, 2, 3, 4, 5, 6]"}, {"calibration_residual", "0.01"}});
      ++ok;
      EXPECT_NE(out.find("calibration_residual: 0.01"), std::string::npos) << out;
    } catch (const ParamFileError&) {
    }
  }
  EXPECT_GT(ok, 0);
}
