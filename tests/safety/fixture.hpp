// Shared workcell for the safety tests: a 6 x 6 x 3 m room, the UR10 at the origin on the floor, a Kinect
// high in a corner looking down at the arm; the monitor configured with the same intrinsics and extrinsic.
#pragma once

#include <pbd/safety/monitor.hpp>
#include <pbd/scene/scene.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace pbd::safety::test {

inline constexpr double kPeriod = 1.0 / 30.0;
inline std::int64_t ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

inline scene::Scene workcell() {
  scene::Scene s;
  s.room.min = {-3.0, -3.0, 0.0};
  s.room.max = {3.0, 3.0, 3.0};
  s.sensor.camera_to_base = scene::look_at({2.6, 1.8, 2.5}, {-0.3, -0.1, 0.5});
  s.sensor.max_range = 8.0;
  return s;
}

inline MonitorConfig monitor_config(const scene::Scene& s) {
  MonitorConfig c;
  c.intrinsics = s.sensor.intrinsics;
  c.camera_to_base = s.sensor.camera_to_base;
  c.sensor.calibration_residual = 0.01;
  c.filter.max_range = 8.0;
  // Test machines are loaded: the deadline fault is tested with a fake clock instead.
  c.faults.processing_deadline = 5.0;
  return c;
}

/// Random joint positions with every moving link capsule clear of the floor (z > radius + 5 cm).
inline ur::Vec6 random_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> base(-3.1, 3.1), sh(-2.6, -0.6), el(-2.2, 2.2), wr(-3.1, 3.1);
  const ur::Arm& arm = ur::arm(ur::Model::UR10);
  for (;;) {
    ur::Vec6 q{base(rng), sh(rng), el(rng), wr(rng), wr(rng), wr(rng)};
    bool ok = true;
    const auto caps = ur::link_capsules(arm, q);
    // 0 base, 1 shoulder and the upper arm's start are fixed at the base's height.
    if (caps[2].b[2] < caps[2].radius + 0.05) ok = false;
    for (int i = 3; i < ur::kLinkCapsules; ++i)
      if (std::min(caps[i].a[2], caps[i].b[2]) < caps[i].radius + 0.05) ok = false;
    if (ok) return q;
  }
}

/// A monitor whose background is learned from `poses` frames of the empty workcell with the arm at
/// random poses (seeded).
inline void learn_background(SafetyMonitor& m, scene::Renderer& r, scene::Scene s, std::uint64_t seed, int poses = 8) {
  std::mt19937_64 rng(seed);
  std::vector<std::uint16_t> img(kDepthPixels);
  s.people.clear();
  for (int k = 0; k < poses; ++k) {
    s.robot.q = random_pose(rng);
    r.render(s, 0, seed, 1000 + k, img.data());
    RobotState rs;
    rs.q = s.robot.q;
    rs.valid = true;
    DepthImageView v;
    v.data = img.data();
    m.add_background_frame(v, rs);
  }
  m.finish_background();
}

/// Smallest distance between any person capsule and any arm capsule (the ground truth).
inline double true_distance(const scene::Scene& s, double t, std::size_t person) {
  const ur::Arm& arm = ur::arm(s.robot.model);
  double d = INFINITY;
  for (const auto& pc : scene::person_capsules(s.people[person], t))
    for (const auto& ac : ur::link_capsules(arm, s.robot.q)) d = std::min(d, ur::distance_between_capsules(pc, ac));
  return d;
}

}  // namespace pbd::safety::test
