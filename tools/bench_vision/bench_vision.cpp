// pbd_bench_vision — figures of pbd::vision on synthetic pbd::scene frames (docs/benchmarks.md):
//  1. camera calibration vs depth noise: the extrinsic's position and rotation error against the scene's true
//     camera pose, and the residual the calibration reports (RMS, max), over several seeded pose sets;
//  2. tracking accuracy of the vision demo capture on the hand-drawing scene at 30 Hz (per frame where the ball is
//     visible: found fraction, error median / RMS / worst against the ball's true centre);
//  3. the ball detector's time per 640x480 frame, whole frame and tracking window, median and worst, with the
//     baseline of one pass over the frame (depth lookup) measured in the same run.
// Usage: pbd_bench_vision [--sets N (3)] [--poses N (12)]
#include "vision_fixture.hpp"

#include <pbd/vision/capture.hpp>
#include <pbd/vision/hand_scene.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

using namespace pbd;
using namespace pbd::vision;
using namespace pbd::vision::test;

namespace {

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

int main(int argc, char** argv) {
  int sets = 3, poses = 12;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--sets")) sets = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--poses")) poses = std::atoi(argv[i + 1]);
  }
  std::printf("# 1. camera calibration vs depth noise (%d seeded pose sets of %d random poses, ball r = 3.5 cm, 2 camera placements)\n",
              sets, poses);
  std::printf("%-10s %-6s %10s %10s %10s %10s %10s %10s\n", "noise", "sets", "used", "dp_mm_med", "dp_mm_max", "dr_mrad_max",
              "rms_mm_med", "max_mm_max");
  const std::vector<ur::Transform> cameras{calibration_camera(), scene::look_at({0.6, -1.5, 1.3}, {-0.4, -0.25, 0.35})};
  for (double noise : {0.0, 0.7e-3, 1.4e-3, 2.8e-3}) {
    std::vector<double> dp, dr, rms, mx, used;
    int failed = 0;
    for (int s = 0; s < sets; ++s) {
      for (const ur::Transform& cam : cameras) {
        CalibrationConfig cfg;
        scene::Scene sc = calibration_scene(cfg, cam, noise);
        scene::Renderer r(sc.sensor);
        CameraCalibrator cal(cfg);
        const auto qs = calibration_poses(poses, 100 + static_cast<unsigned>(s));
        for (std::size_t i = 0; i < qs.size(); ++i) {
          const auto img = render_pose(r, sc, cfg, qs[i], 100 + static_cast<unsigned>(s), i);
          cal.add({img.data()}, qs[i]);
        }
        try {
          const CalibrationResult res = cal.solve();
          dp.push_back(distance(res.camera_to_base.p, cam.p) * 1000);
          dr.push_back(rotation_error(res.camera_to_base, cam) * 1000);
          rms.push_back(res.rms * 1000);
          mx.push_back(res.max * 1000);
          used.push_back(res.used);
        } catch (const CalibrationError& e) {
          ++failed;
          std::printf("  (noise %.1e set %d: %s)\n", noise, s, e.what());
        }
      }
    }
    std::printf("%-10.1e %-6zu %10.1f %10.2f %10.2f %10.2f %10.2f %10.2f%s\n", noise, dp.size(), percentile(used, 0.5),
                percentile(dp, 0.5), percentile(dp, 1.0), percentile(dr, 1.0), percentile(rms, 0.5), percentile(mx, 1.0),
                failed ? "  (some sets failed)" : "");
  }

  std::printf("\n# 2. tracking accuracy of the vision demo capture (hand-drawing scene, 3 takes, 30 Hz, Kinect noise)\n");
  HandDrawing d;
  scene::Scene hs = hand_scene(d, 1.4e-3);
  scene::Renderer hr(hs.sensor);
  CaptureConfig cc = default_capture_config();
  cc.camera_to_base = hs.sensor.camera_to_base;
  VisionCapture cap(cc);
  std::vector<double> err;
  int visible = 0, saved = 0;
  std::vector<std::uint16_t> img(static_cast<std::size_t>(safety::kDepthPixels));
  const int frames = static_cast<int>(hand_duration(d) * 30) + 3;
  for (int f = 0; f < frames; ++f) {
    const double t = f / 30.0;
    place_hand(hs, d, t);
    hr.render(hs, t, 7, static_cast<std::uint64_t>(f), img.data());
    safety::DepthImageView v{img.data()};
    v.seq = static_cast<std::uint64_t>(f);
    v.stamp_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    const CaptureStep st = cap.feed(v);
    const HandState h = hand_state(d, t);
    if (!st.background && h.visible) {
      ++visible;
      if (st.found) err.push_back(distance(st.position, h.ball) * 1000);
    }
    for (const auto& o : cap.take_outcomes())
      if (o.kind == recorder::OutcomeKind::Saved) ++saved;
  }
  double ss = 0;
  for (double e : err) ss += e * e;
  std::printf("visible frames %d, ball found in %zu (%.1f %%); error median %.2f mm, rms %.2f mm, p95 %.2f mm, worst %.2f mm; %d demonstrations saved\n",
              visible, err.size(), 100.0 * static_cast<double>(err.size()) / std::max(1, visible), percentile(err, 0.5),
              std::sqrt(ss / static_cast<double>(std::max<std::size_t>(1, err.size()))), percentile(err, 0.95), percentile(err, 1.0), saved);

  std::printf("\n# 3. ball detector time per 640x480 frame (one core)\n");
  SphereDetectorConfig dc = cc.detector;
  SphereDetector det(dc);
  place_hand(hs, d, d.lead_in_s + d.hold_start_s + 0.5 * d.draw_s);
  hr.render(hs, 0, 7, 1, img.data());
  const SphereDetection first = det.detect({img.data()});
  std::vector<double> base, full, roi;
  volatile double sink = 0;
  for (int rep = 0; rep < 60; ++rep) {
    double t0 = now_s();
    double acc = 0;   // baseline: one pass over the frame, raw -> metres
    for (int i = 0; i < safety::kDepthPixels; ++i) acc += safety::raw_to_metres(img[static_cast<std::size_t>(i)]);
    sink = sink + acc;
    base.push_back((now_s() - t0) * 1e3);
    t0 = now_s();
    const SphereDetection a = det.detect({img.data()});
    full.push_back((now_s() - t0) * 1e3);
    t0 = now_s();
    const Roi w{static_cast<int>(first.u) - 60, static_cast<int>(first.v) - 60, static_cast<int>(first.u) + 61, static_cast<int>(first.v) + 61};
    const SphereDetection b = det.detect({img.data()}, nullptr, w);
    roi.push_back((now_s() - t0) * 1e3);
    sink = sink + a.centre[0] + b.centre[0];
  }
  std::printf("%-34s %10s %10s\n", "", "median_ms", "worst_ms");
  std::printf("%-34s %10.2f %10.2f\n", "baseline: raw -> metres, one pass", percentile(base, 0.5), percentile(base, 1.0));
  std::printf("%-34s %10.2f %10.2f\n", "detect, whole frame (no mask)", percentile(full, 0.5), percentile(full, 1.0));
  std::printf("%-34s %10.2f %10.2f\n", "detect, 121x121 tracking window", percentile(roi, 0.5), percentile(roi, 1.0));
  return 0;
}
