// pbd::vision calibration: the marker found in synthetic depth frames at known robot poses, the camera-to-base
// transform recovered at a known extrinsic with Kinect noise; degenerate pose sets refused with a clear error.
#include "vision_fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

using namespace pbd;
using namespace pbd::vision;
using namespace pbd::vision::test;

namespace {

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

}  // namespace

TEST(SphereDetector, FindsTheMarkerAtItsRenderedCentre) {
  CalibrationConfig cfg;
  scene::Scene s = calibration_scene(cfg, calibration_camera(), 1.4e-3);
  scene::Renderer r(s.sensor);
  SphereDetector det(cfg.detector);
  const ur::Transform base_to_cam = ur::inverse(calibration_camera());
  int found = 0, right = 0;
  double worst = 0;
  const auto poses = calibration_poses(12, 3);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto img = render_pose(r, s, cfg, poses[i], 11, i);
    const SphereDetection d = det.detect({img.data()});
    const ur::Vec3 truth = ur::transform_point(base_to_cam, marker_position(cfg, poses[i]));
    if (!d.found) continue;
    ++found;
    const double e = distance(d.centre, truth);
    if (e < 0.006) {
      ++right;
      worst = std::max(worst, e);
    }
  }
  std::printf("marker found in %d of %zu poses, %d within 6 mm (worst of those %.2f mm)\n", found, poses.size(), right,
              worst * 1000);
  EXPECT_GE(right, 10);            // measured: 10 of 12 random poses (the ball hidden behind the wrist in the others)
  EXPECT_EQ(found, right);         // where it is hidden, nothing else (the arm's capsule ends have other radii)
}

TEST(SphereDetector, NothingInAnEmptyRoom) {
  CalibrationConfig cfg;
  scene::Scene s = calibration_scene(cfg, calibration_camera(), 1.4e-3);
  s.robot.visible = false;
  scene::Renderer r(s.sensor);
  SphereDetector det(cfg.detector);
  const auto img = r.render(s, 0.0, 5, 0);
  EXPECT_FALSE(det.detect({img.data()}).found);
  std::vector<std::uint16_t> wrong(100, 500);
  EXPECT_FALSE(det.detect({wrong.data(), 10, 10}).found);   // wrong size: not found, no crash
}

namespace {

CalibrationResult calibrate(double noise, const ur::Transform& camera, int poses, unsigned seed) {
  CalibrationConfig cfg;
  scene::Scene s = calibration_scene(cfg, camera, noise);
  scene::Renderer r(s.sensor);
  CameraCalibrator cal(cfg);
  const auto qs = calibration_poses(poses, seed);
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const auto img = render_pose(r, s, cfg, qs[i], seed, i);
    cal.add({img.data()}, qs[i], "pose " + std::to_string(i));
  }
  return cal.solve();
}

}  // namespace

TEST(CameraCalibration, RecoversTheExtrinsicWithKinectNoise) {
  const ur::Transform truth = calibration_camera();
  const CalibrationResult res = calibrate(1.4e-3, truth, 12, 3);
  const double dp = distance(res.camera_to_base.p, truth.p), dr = rotation_error(res.camera_to_base, truth);
  std::printf("used %d, dropped %zu, not seen %zu: position error %.2f mm, rotation error %.2f mrad, residual rms %.2f mm max %.2f mm\n",
              res.used, res.dropped.size(), res.not_seen.size(), dp * 1000, dr * 1000, res.rms * 1000, res.max * 1000);
  EXPECT_GE(res.used, 9);
  EXPECT_LT(dp, 0.005);     // stated tolerance: 5 mm
  EXPECT_LT(dr, 0.005);     // and 5 mrad (0.29 deg)
  EXPECT_GT(res.rms, 0.0);  // the Kinect's noise shows in the residual
  EXPECT_LT(res.max, 0.006);
  const ur::Vec6 pose = ur::transform_to_pose(truth);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(res.extrinsic[i], pose[i], 0.005);
}

TEST(CameraCalibration, AnotherCameraPlacementToo) {
  const ur::Transform truth = scene::look_at({0.6, -1.5, 1.3}, {-0.4, -0.25, 0.35});
  const CalibrationResult res = calibrate(1.4e-3, truth, 12, 5);
  const double dp = distance(res.camera_to_base.p, truth.p), dr = rotation_error(res.camera_to_base, truth);
  std::printf("used %d: position error %.2f mm, rotation error %.2f mrad, residual rms %.2f mm\n", res.used, dp * 1000, dr * 1000,
              res.rms * 1000);
  EXPECT_GE(res.used, 6);
  EXPECT_LT(dp, 0.005);
  EXPECT_LT(dr, 0.005);
}

TEST(CameraCalibration, RigidFitIsExactWithoutNoise) {
  const ur::Transform T = ur::pose_to_transform({0.3, -1.2, 0.9, 0.4, -2.0, 0.7});
  std::vector<ur::Vec3> cam{{0.1, 0.2, 1.5}, {-0.3, 0.1, 1.2}, {0.2, -0.25, 1.8}, {0.0, 0.0, 1.0}, {0.4, 0.3, 2.0}};
  std::vector<ur::Vec3> base;
  for (const auto& c : cam) base.push_back(ur::transform_point(T, c));
  const RigidFit f = fit_rigid(cam, base);
  EXPECT_LT(distance(f.transform.p, T.p), 1e-9);
  EXPECT_LT(rotation_error(f.transform, T), 1e-9);
  EXPECT_LT(f.max, 1e-9);
  // three non-collinear points are enough; a mirrored set is never returned as a reflection
  const RigidFit f3 = fit_rigid({cam[0], cam[1], cam[2]}, {base[0], base[1], base[2]});
  EXPECT_LT(rotation_error(f3.transform, T), 1e-9);
}

TEST(CameraCalibration, DegeneratePoseSetsAreRefusedClearly) {
  const ur::Transform T = ur::pose_to_transform({0.3, -1.2, 0.9, 0.4, -2.0, 0.7});
  std::vector<ur::Vec3> line{{0, 0, 1}, {0.1, 0, 1}, {0.2, 0, 1}, {0.3, 0.001, 1}}, base;
  for (const auto& c : line) base.push_back(ur::transform_point(T, c));
  std::string m = message_of([&] { fit_rigid(line, base); });
  EXPECT_NE(m.find("collinear"), std::string::npos) << m;
  EXPECT_NE(m.find("min_spread"), std::string::npos) << m;
  m = message_of([&] { fit_rigid({line[0], line[1]}, {base[0], base[1]}); });
  EXPECT_NE(m.find("too few point pairs: 2"), std::string::npos) << m;
  m = message_of([&] { fit_rigid({line[0], line[1], line[2]}, {base[0], base[1]}); });
  EXPECT_NE(m.find("3 camera points but 2 base points"), std::string::npos) << m;
  std::vector<ur::Vec3> bad = line;
  bad[2][1] = std::nan("");
  m = message_of([&] { fit_rigid(bad, base); });
  EXPECT_NE(m.find("point pair 2"), std::string::npos) << m;

  // the calibrator: too few poses with the marker seen, naming the ones where it was not
  CalibrationConfig cfg;
  CameraCalibrator cal(cfg);
  for (int i = 0; i < 3; ++i) {
    Observation o;
    o.base = {0.1 * i, 0.05 * i * i, 0.5};
    o.detection.found = true;
    o.detection.centre = ur::transform_point(ur::inverse(T), o.base);
    o.label = "pose " + std::to_string(i);
    cal.add(o);
  }
  Observation hidden;
  hidden.label = "frame_0007.pgm";
  cal.add(hidden);
  m = message_of([&] { cal.solve(); });
  EXPECT_NE(m.find("too few poses with the marker seen: 3 < min_poses 4"), std::string::npos) << m;
  EXPECT_NE(m.find("frame_0007.pgm"), std::string::npos) << m;
  // poses that move the marker along one line only (e.g. only the base joint... here: a straight line)
  CameraCalibrator line_cal(cfg);
  for (int i = 0; i < 5; ++i) {
    Observation o;
    o.base = {0.1 * i, 0.2 * i, 0.5};
    o.detection.found = true;
    o.detection.centre = ur::transform_point(ur::inverse(T), o.base);
    line_cal.add(o);
  }
  m = message_of([&] { line_cal.solve(); });
  EXPECT_NE(m.find("collinear"), std::string::npos) << m;
  // bad configuration: named field
  cfg.min_poses = 2;
  m = message_of([&] { CameraCalibrator c(cfg); });
  EXPECT_NE(m.find("min_poses = 2"), std::string::npos) << m;
}

TEST(CameraCalibration, AnOutlierIsDroppedAndReported) {
  const ur::Transform T = ur::pose_to_transform({0.3, -1.2, 0.9, 0.4, -2.0, 0.7});
  CalibrationConfig cfg;
  CameraCalibrator cal(cfg);
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 0.001);
  for (int i = 0; i < 8; ++i) {
    Observation o;
    o.base = {-0.5 + 0.13 * i, 0.3 * std::sin(i), 0.3 + 0.05 * (i % 3)};
    o.detection.found = true;
    o.detection.centre = ur::transform_point(ur::inverse(T), o.base);
    for (int k = 0; k < 3; ++k) o.detection.centre[k] += n(rng);
    if (i == 5) o.detection.centre[0] += 0.25;   // a wrong sphere
    cal.add(o);
  }
  const CalibrationResult r = cal.solve();
  ASSERT_EQ(r.dropped.size(), 1u);
  EXPECT_EQ(r.dropped[0], 5);
  EXPECT_EQ(r.used, 7);
  EXPECT_LT(distance(r.camera_to_base.p, T.p), 0.01);   // 1 mm noise at a lever arm of ~1.5 m
  EXPECT_LT(rotation_error(r.camera_to_base, T), 0.005);
  EXPECT_TRUE(std::isnan(r.residuals[5]));
}
