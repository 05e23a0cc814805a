// Synthetic calibration scenes for the pbd::vision tests and benchmark: the UR10 with a ball marker on a
// stick (the tool), seen by a Kinect at a known extrinsic.
#pragma once

#include <pbd/scene/scene.hpp>
#include <pbd/vision/calibration.hpp>

#include <random>
#include <vector>

namespace pbd::vision::test {

/// The camera of the calibration scenes: beside and above the robot, looking at its workspace.
inline ur::Transform calibration_camera() { return scene::look_at({-1.3, -1.2, 1.2}, {-0.4, -0.25, 0.4}); }

inline scene::Scene calibration_scene(const CalibrationConfig& cfg, const ur::Transform& camera, double noise) {
  scene::Scene s;
  s.room.min = {-2.0, -2.0, 0.0};
  s.room.max = {3.5, 3.0, 3.0};
  s.robot.tcp = cfg.marker_offset;
  s.robot.tool_radius = 0.012;   // the stick from the flange to the ball
  s.sensor.camera_to_base = camera;
  s.sensor.noise_coefficient = noise;
  return s;
}

/// Robot poses spread over the workspace (seeded): the wrist turned so the ball faces the camera.
inline std::vector<ur::Vec6> calibration_poses(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<ur::Vec6> out;
  for (int i = 0; i < n; ++i) {
    out.push_back({0.35 + 0.45 * u(rng), -1.75 + 0.35 * u(rng), 1.75 + 0.4 * u(rng), -1.2 + 0.5 * u(rng),
                   -1.57 + 0.5 * u(rng), 0.0});
  }
  return out;
}

/// Renders the scene with the arm at q and the marker ball in place.
inline std::vector<std::uint16_t> render_pose(scene::Renderer& r, scene::Scene s, const CalibrationConfig& cfg,
                                              const ur::Vec6& q, std::uint64_t seed, std::uint64_t frame) {
  s.robot.q = q;
  const ur::Vec3 m = marker_position(cfg, q);
  s.objects = {{m, m, cfg.detector.radius}};
  return r.render(s, 0.0, seed, frame);
}

inline double rotation_error(const ur::Transform& a, const ur::Transform& b) {
  const ur::Mat3 d = ur::multiply(a.R, ur::transpose(b.R));
  const ur::Vec3 rv = ur::matrix_to_rotvec(d);
  return std::sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
}

inline double distance(const ur::Vec3& a, const ur::Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace pbd::vision::test
