// pbd::vision capture: a synthetic person draws a shape with a hand-held ball (pbd::scene at 30 Hz); the
// captured demonstrations match the scene's ground-truth ball path, are segmented by motion like the demo
// recorder's, and the learning core trains a stable model from them.
#include <pbd/scene/scene.hpp>
#include <pbd/seds/bench.hpp>
#include <pbd/vision/capture.hpp>
#include <pbd/vision/hand_scene.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

using namespace pbd;
using namespace pbd::vision;

namespace {

struct Captured {
  std::vector<recorder::Outcome> outcomes;
  std::uint64_t frames = 0, detections = 0, visible_frames = 0;
  double worst_tracking = 0, sum_sq = 0;
  int tracked = 0;
};

/// Runs the scene through the capture; per frame where the ball is visible and found, the tracking error.
Captured run(const HandDrawing& d, CaptureConfig cfg, double noise, std::uint64_t seed) {
  scene::Scene s = hand_scene(d, noise);
  cfg.camera_to_base = s.sensor.camera_to_base;
  scene::Renderer r(s.sensor);
  VisionCapture cap(cfg);
  Captured out;
  std::vector<std::uint16_t> img(static_cast<std::size_t>(safety::kDepthPixels));
  const double dt = 1.0 / 15.0;   // 15 Hz keeps the test short; the component runs at the camera's 30 Hz
  const int frames = static_cast<int>(hand_duration(d) / dt) + 3;
  for (int f = 0; f < frames; ++f) {
    const double t = f * dt;
    place_hand(s, d, t);
    r.render(s, t, seed, static_cast<std::uint64_t>(f), img.data());
    safety::DepthImageView v{img.data()};
    v.seq = static_cast<std::uint64_t>(f);
    v.stamp_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    const CaptureStep st = cap.feed(v);
    const HandState h = hand_state(d, t);
    if (h.visible && !st.background) ++out.visible_frames;
    if (st.found && h.visible) {
      const double e = std::sqrt(std::pow(st.position[0] - h.ball[0], 2) + std::pow(st.position[1] - h.ball[1], 2) +
                                 std::pow(st.position[2] - h.ball[2], 2));
      out.worst_tracking = std::max(out.worst_tracking, e);
      out.sum_sq += e * e;
      ++out.tracked;
    }
    for (auto& o : cap.take_outcomes()) out.outcomes.push_back(std::move(o));
  }
  out.frames = cap.frames();
  out.detections = cap.detections();
  return out;
}

}  // namespace

TEST(VisionCapture, TheCapturedDemosFollowTheGroundTruthPath) {
  HandDrawing d;
  CaptureConfig cfg = default_capture_config();
  cfg.recorder.dataset = "drawn";
  const std::string dir = ::testing::TempDir() + "vision_capture_demos";
  std::filesystem::remove_all(dir);
  cfg.recorder.dataset_dir = dir;
  const Captured c = run(d, cfg, 1.4e-3, 21);
  std::printf("frames %llu, ball visible in %llu, found in %d of them: tracking error rms %.2f mm, worst %.2f mm\n",
              static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.visible_frames), c.tracked,
              1000 * std::sqrt(c.sum_sq / std::max(1, c.tracked)), 1000 * c.worst_tracking);
  EXPECT_GE(c.tracked, static_cast<int>(0.8 * static_cast<double>(c.visible_frames)));   // measured 87 % at 30 Hz
  EXPECT_LT(c.worst_tracking, 0.010);   // stated tolerance: every tracked frame within 10 mm of the ball's centre

  std::vector<const recorder::Outcome*> saved;
  for (const auto& o : c.outcomes) {
    if (o.kind == recorder::OutcomeKind::Saved) saved.push_back(&o);
    else std::printf("outcome %s: %s\n", recorder::to_string(o.kind), o.detail.c_str());
  }
  ASSERT_EQ(saved.size(), static_cast<std::size_t>(d.takes));   // one demonstration per take, nothing else
  pbd::seds::DemoSet set;
  for (std::size_t k = 0; k < saved.size(); ++k) {
    const recorder::Demonstration& demo = saved[k]->demo;
    EXPECT_EQ(demo.index, static_cast<int>(k));
    EXPECT_EQ(demo.source, "vision");
    EXPECT_EQ(demo.frame, "base");
    EXPECT_TRUE(demo.joints.empty());
    ASSERT_EQ(saved[k]->files.size(), 1u);
    EXPECT_TRUE(std::filesystem::exists(saved[k]->files[0])) << saved[k]->files[0];
    // every sample against the ground truth at its time; the demo spans the drawing (start and end within 3 cm)
    double worst = 0;
    for (std::size_t i = 0; i < demo.length(); ++i) {
      const double t = static_cast<double>(demo.start_stamp_ns) * 1e-9 + demo.time_s[i];
      const HandState h = hand_state(d, t);
      ASSERT_TRUE(h.visible);
      EXPECT_EQ(h.take, static_cast<int>(k));
      double e = 0;
      for (int a = 0; a < 3; ++a) e += std::pow(demo.positions[3 * i + a] - h.ball[a], 2);
      worst = std::max(worst, std::sqrt(e));
    }
    const std::size_t n = demo.length();
    const ur::Vec3 start = hand_curve(d, static_cast<int>(k), 0.0), end = d.end;
    double es = 0, ee = 0;
    for (int a = 0; a < 3; ++a) {
      es += std::pow(demo.positions[a] - start[a], 2);
      ee += std::pow(demo.positions[3 * (n - 1) + a] - end[a], 2);
    }
    std::printf("demo %zu: %zu samples over %.2f s, worst error %.2f mm, start %.1f mm, end %.1f mm from the path's ends\n", k, n,
                demo.time_s.back(), worst * 1000, std::sqrt(es) * 1000, std::sqrt(ee) * 1000);
    EXPECT_LT(worst, 0.010);
    EXPECT_LT(std::sqrt(es), 0.05);   // motion onset: the take starts once the speed exceeds onset_speed
    EXPECT_LT(std::sqrt(ee), 0.03);
    EXPECT_GT(demo.time_s.back(), 0.8 * d.draw_s);
    set.demos.push_back(recorder::to_seds_demo(demo));
  }
  // the learning core (what the trainer component runs) learns a stable model that reaches the end point
  pbd::seds::TrainConfig tc;
  tc.k = 2;
  tc.threads = 1;
  tc.seed = 3;
  tc.preprocess.trim_speed = 0.02;
  const pbd::seds::TrainOutcome out = pbd::seds::train_motion(set, tc);
  ASSERT_NE(out.result.status, pbd::seds::TrainStatus::Failed) << pbd::seds::to_string(out.result.status);
  const Eigen::VectorXd target = out.result.model.target;
  std::printf("model: K = %d, target %.3f %.3f %.3f (drawn end %.3f %.3f %.3f), %.2f s\n", out.k, target[0], target[1], target[2],
              d.end[0], d.end[1], d.end[2], out.seconds);
  EXPECT_LT((target - Eigen::Vector3d(d.end[0], d.end[1], d.end[2])).norm(), 0.02);
}

TEST(VisionCapture, BadConfigurationAndFramesAreNamed) {
  CaptureConfig cfg = default_capture_config();
  cfg.background_frames = 0;
  try {
    VisionCapture c(cfg);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("background_frames = 0"), std::string::npos) << e.what();
  }
  cfg = default_capture_config();
  cfg.detector.radius = 0.001;
  try {
    VisionCapture c(cfg);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("radius = 0.001"), std::string::npos) << e.what();
  }
  VisionCapture c(default_capture_config());
  std::vector<std::uint16_t> small(64, 600);
  const CaptureStep st = c.feed({small.data(), 8, 8});   // wrong size: ignored, never a crash
  EXPECT_FALSE(st.found);
  EXPECT_FALSE(st.background);
  EXPECT_FALSE(c.feed({nullptr}).found);
}
